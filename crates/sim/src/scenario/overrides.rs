//! Dotted-key edits of a scenario's TOML (`mission.forward_speed = 0.6`), shared by
//! [`Scenario::with_overrides`](crate::Scenario::with_overrides) and batches.

/// Sets `key` (dotted, e.g. `controller.pfl.z.k1`) in `table` to `value`, creating the
/// tables on the way. A part may index an array of tables that the scenario has
/// (`vehicles[1].mass`: a team's second vehicle). Fails when a part of the path is a value,
/// not a table, or an index is beyond the array (the message does not repeat the key).
pub fn set(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(format!("`{key}` is not a dotted key"));
    }
    let mut parts = key.split('.').peekable();
    let mut current = table;
    while let Some(part) = parts.next() {
        let last = parts.peek().is_none();
        let (name, index) = indexed(part)?;
        let next = match index {
            None if last => {
                current.insert(name.to_string(), value);
                return Ok(());
            }
            None => current.entry(name.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new())),
            Some(i) => {
                let array = current
                    .get_mut(name)
                    .and_then(toml::Value::as_array_mut)
                    .ok_or_else(|| format!("the scenario has no array `{name}`"))?;
                let count = array.len();
                let element = array.get_mut(i).ok_or_else(|| format!("`{name}` has {count} entries, not {}", i + 1))?;
                if last {
                    *element = value;
                    return Ok(());
                }
                element
            }
        };
        current = next.as_table_mut().ok_or_else(|| format!("`{part}` is not a table in the scenario"))?;
    }
    unreachable!("a key with no empty part has a last part")
}

/// A key's part as a name and an optional index: `vehicles[1]` is (`vehicles`, 1).
fn indexed(part: &str) -> Result<(&str, Option<usize>), String> {
    match part.split_once('[') {
        None => Ok((part, None)),
        Some((name, rest)) => {
            let index = rest.strip_suffix(']').and_then(|i| i.parse().ok());
            match index {
                Some(i) if !name.is_empty() => Ok((name, Some(i))),
                _ => Err(format!("`{part}` is not NAME or NAME[INDEX]")),
            }
        }
    }
}

/// Parses one `KEY=VALUE` assignment, as `slung run --set` takes them: the value is TOML
/// (`0.6`, `true`, `"zstd"`, `[0.0, 3.0, 0.0]`); a bare word (`lattice_planner`) is a string.
pub fn parse_assignment(text: &str) -> Result<(String, toml::Value), String> {
    let (key, value) =
        text.split_once('=').ok_or_else(|| format!("`{text}` is not KEY=VALUE (e.g. mission.forward_speed=0.6)"))?;
    let (key, value) = (key.trim(), value.trim());
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(format!("`{key}` is not a dotted key (e.g. mission.forward_speed)"));
    }
    let parsed = toml::from_str::<toml::Table>(&format!("v = {value}")).ok().and_then(|mut t| t.remove("v"));
    let bare_word = value.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && value.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    match parsed {
        Some(value) => Ok((key.to_string(), value)),
        None if bare_word => Ok((key.to_string(), toml::Value::String(value.to_string()))),
        None => Err(format!("`{key}`: `{value}` is not a TOML value (a number, true, \"text\", [1.0, 2.0])")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assignments_take_toml_values_and_bare_words() {
        assert_eq!(parse_assignment("mission.forward_speed=0.6").unwrap().1, toml::Value::Float(0.6));
        assert_eq!(parse_assignment("log.compression = \"zstd\"").unwrap().1, toml::Value::String("zstd".into()));
        assert_eq!(
            parse_assignment("avoidance.kind=lattice_planner").unwrap(),
            ("avoidance.kind".to_string(), toml::Value::String("lattice_planner".into()))
        );
        let wind = parse_assignment("environment.wind.mean=[0.0, 3.0, 0.0]").unwrap().1;
        assert_eq!(wind.as_array().map(Vec::len), Some(3));
        assert!(parse_assignment("mission.forward_speed").unwrap_err().contains("not KEY=VALUE"));
        assert!(parse_assignment("=1").unwrap_err().contains("not a dotted key"));
        assert!(parse_assignment("load.mass=0.1 kg").unwrap_err().contains("not a TOML value"));
    }

    #[test]
    fn sets_nested_keys_and_refuses_to_descend_into_values() {
        let mut table: toml::Table = toml::from_str("name = \"x\"\n[mission]\nforward_speed = 0.3\n").unwrap();
        set(&mut table, "mission.forward_speed", toml::Value::Float(0.6)).unwrap();
        set(&mut table, "controller.pfl.z.k1", toml::Value::Float(2.0)).unwrap();
        assert_eq!(table["mission"]["forward_speed"].as_float(), Some(0.6));
        assert_eq!(table["controller"]["pfl"]["z"]["k1"].as_float(), Some(2.0));
        assert!(set(&mut table, "name.first", toml::Value::Integer(1)).unwrap_err().contains("`name` is not a table"));
        assert!(set(&mut table, "", toml::Value::Integer(1)).is_err());
        assert!(set(&mut table, "mission..x", toml::Value::Integer(1)).is_err());
    }

    /// A team's vehicle is set by its index; an index beyond the team, or into a key that is
    /// not an array, is refused with the key.
    #[test]
    fn indexes_an_array_of_tables_it_has() {
        let mut table: toml::Table = toml::from_str(
            "[[vehicles]]\nname = \"a\"\n[[vehicles]]\nname = \"b\"\n[vehicles.initial]\nposition = [0.0, 0.0, 1.0]\n",
        )
        .unwrap();
        set(&mut table, "vehicles[1].mass", toml::Value::Float(0.5)).unwrap();
        set(&mut table, "vehicles[1].initial.velocity", toml::Value::Float(1.0)).unwrap();
        assert_eq!(table["vehicles"][1]["mass"].as_float(), Some(0.5));
        assert_eq!(table["vehicles"][1]["initial"]["velocity"].as_float(), Some(1.0));
        assert!(table["vehicles"][0].get("mass").is_none());
        let beyond = set(&mut table, "vehicles[2].mass", toml::Value::Float(0.5)).unwrap_err();
        assert!(beyond.contains("has 2 entries, not 3"), "{beyond}");
        assert!(set(&mut table, "mission[0].x", toml::Value::Float(0.5)).unwrap_err().contains("no array `mission`"));
        assert!(set(&mut table, "vehicles[x].mass", toml::Value::Float(0.5)).unwrap_err().contains("NAME[INDEX]"));
    }
}
