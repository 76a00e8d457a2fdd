//! Errors of the library: a scenario that does not load (with where and which key), and a run
//! that could not be carried out.

/// A place in a scenario file: 1-based line and column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Location {
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
}

/// A scenario that failed to load: the file, where in it (unless the file could not be read
/// at all, or the problem is at an override), which dotted key, and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "{file}{}{}: {}{message}",
    location.map(|l| format!(":{}:{}", l.line, l.column)).unwrap_or_default(),
    assignment.as_ref().map(|a| format!(": {a}")).unwrap_or_default(),
    key.as_ref().map(|k| format!("`{k}`: ")).unwrap_or_default()
)]
pub struct ScenarioError {
    /// The file as given (or a name for text that came from elsewhere).
    pub file: String,
    /// Where in the file, when the text could be read and the problem is at a line of it.
    pub location: Option<Location>,
    /// The override the problem is at ([`Scenario::with_overrides`](crate::Scenario::with_overrides)),
    /// as `key=value` (`load.mass=nan`; the command line puts what was typed, `--set
    /// load.mass=nan`): an override is no line of the file, so `location` is then `None`.
    pub assignment: Option<String>,
    /// Dotted key path (`obstacles[2].radius`), when the problem has one.
    pub key: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl ScenarioError {
    /// An error about the file as a whole (it cannot be read): no line, no key.
    pub fn unreadable(file: impl Into<String>, error: &std::io::Error) -> Self {
        Self {
            file: file.into(),
            location: None,
            assignment: None,
            key: None,
            message: format!("cannot read: {error}"),
        }
    }

    /// An error at byte `offset` of `source` (the text of `file`).
    pub(crate) fn at(file: &str, source: &str, offset: usize, key: Option<String>, message: String) -> Self {
        let (line, column) = crate::location::line_column(source, offset);
        Self { file: file.to_string(), location: Some(Location { line, column }), assignment: None, key, message }
    }
}

/// Why a run could not be carried out (a run that ends badly is not an error: it has an
/// [`Outcome`](crate::Outcome)).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// The log could not be created (a bad path, a full disk): nothing was run.
    #[error("cannot create the log {path}: {source}")]
    CreateLog {
        /// The log's path.
        path: std::path::PathBuf,
        /// What the file system said.
        source: std::io::Error,
    },
    /// The log could not be written or completed; the partial file was removed.
    #[error("cannot write the log {path}: {message}")]
    WriteLog {
        /// The log's path.
        path: std::path::PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The live view's server could not be started (the address in use, say): nothing was run.
    #[error("cannot serve the live view on {address}: {message}")]
    Live {
        /// The address asked for.
        address: String,
        /// What went wrong.
        message: String,
    },
    /// A run of one plant was asked of a scenario that flies another (a `Run` of one vehicle
    /// for a team's scenario, or the reverse): nothing was run.
    #[error("scenario `{scenario}` flies another plant (one vehicle, or a `[[vehicles]]` team) than the run asked for")]
    OtherPlant {
        /// The scenario's name.
        scenario: String,
    },
}
