//! Dotted-key edits of a scenario's TOML (`mission.forward_speed = 0.6`), shared by
//! [`Scenario::with_overrides`](crate::Scenario::with_overrides) and batches.

/// Sets `key` (dotted, e.g. `controller.pfl.z.k1`) in `table` to `value`, creating the
/// tables on the way. Fails when a part of the path is a value, not a table.
pub fn set(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(format!("`{key}` is not a dotted key"));
    }
    let mut parts = key.split('.').peekable();
    let mut current = table;
    while let Some(part) = parts.next() {
        if parts.peek().is_none() {
            current.insert(part.to_string(), value);
            return Ok(());
        }
        let entry = current.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        current = entry.as_table_mut().ok_or_else(|| format!("`{key}`: `{part}` is not a table in the scenario"))?;
    }
    unreachable!("a key with no empty part has a last part")
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
