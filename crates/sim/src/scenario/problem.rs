//! A problem of a scenario: the dotted key it is at and what is wrong there, and a library's
//! error put at the scenario key of the parameter it names.

/// What is wrong at a dotted scenario key (located in the file when it is reported).
pub(crate) struct Problem {
    pub(crate) key: String,
    pub(crate) message: String,
}

/// The problem `message` at `key`.
pub(crate) fn problem(key: impl Into<String>, message: impl Into<String>) -> Problem {
    Problem { key: key.into(), message: message.into() }
}

/// An error at `key` if any of `values` is NaN or infinite.
pub(crate) fn finite(key: &str, values: &[f64]) -> Result<(), Problem> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(_) => Err(problem(key, "must be finite (no NaN or inf)")),
        None => Ok(()),
    }
}

/// Scenario keys whose library parameter has another name (the libraries name a parameter
/// by its field; the file may name it with its unit or under another table).
const KEY_ALIASES: [(&str, &str); 3] = [
    ("gravity", "environment.gravity"),
    ("vehicle.inertia", "vehicle.inertia_diagonal"),
    ("vehicle.motor_time_constant", "vehicle.motor_time_constant_s"),
];

/// The scenario key of a library parameter.
fn scenario_key(library_key: &str) -> &str {
    KEY_ALIASES.iter().find(|(from, _)| *from == library_key).map_or(library_key, |(_, to)| to)
}

/// A library error as a problem: at the parameter it names (its key, carried as data), else
/// at `table`, the part of the scenario that was being built.
pub(crate) fn library(table: &str, key: Option<&'static str>, error: impl std::fmt::Display) -> Problem {
    let message = error.to_string();
    // The located error names the key already: a library message that opens with it
    // ("parameter `load.mass` = 0 is invalid: …") keeps only what follows ("0 is invalid: …").
    let message = key
        .and_then(|key| {
            ["field parameter ", "parameter ", ""]
                .iter()
                .find_map(|opening| message.strip_prefix(&format!("{opening}`{key}` = ")))
        })
        .map_or_else(|| message.clone(), str::to_string);
    problem(key.map_or(table, scenario_key), message)
}
