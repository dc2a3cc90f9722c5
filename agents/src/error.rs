//! The one error type of the planning core.

/// Everything that can go wrong in `halffold-agents`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A planner or cost setting is out of its allowed range.
    #[error("invalid config: `{field}` {reason}")]
    InvalidConfig {
        /// Name of the offending field, e.g. `temperature`.
        field: String,
        /// What is allowed.
        reason: String,
    },
    /// An array handed to the planner has the wrong size.
    #[error("`{what}` must hold {expected} values, got {got}")]
    Shape {
        /// Which argument.
        what: &'static str,
        /// The expected shape, in words.
        expected: String,
        /// The size received.
        got: usize,
    },
    /// The ask/tell protocol was broken (e.g. `tell` without a pending `ask`).
    #[error("planner protocol: {0}")]
    Protocol(&'static str),
    /// The simulator failed (oracle rollouts).
    #[error(transparent)]
    Env(#[from] halffold_env::Error),
}

/// `Result` with the crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// Shorthand for [`Error::InvalidConfig`].
    pub fn config(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::InvalidConfig { field: field.into(), reason: reason.into() }
    }

    /// Shorthand for [`Error::Shape`].
    pub fn shape(what: &'static str, expected: impl Into<String>, got: usize) -> Self {
        Error::Shape { what, expected: expected.into(), got }
    }
}

/// Deserialises `value`, naming the failing field's dotted path after `prefix` (`horizon`,
/// `cost.w1`), as the env's arguments do.
pub(crate) fn parse<T: serde::de::DeserializeOwned>(value: serde_json::Value, prefix: &str) -> Result<T> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let field = if path == "." { prefix.trim_end_matches('.').to_string() } else { format!("{prefix}{path}") };
        let field = if field.is_empty() { "config".to_string() } else { field };
        let inner = e.into_inner().to_string();
        // Python sends non-finite floats as strings (JSON has no NaN): say so plainly.
        let reason = if ["\"NaN\"", "\"Infinity\"", "\"-Infinity\""].iter().any(|s| inner.contains(s)) {
            "must be a finite number".to_string()
        } else {
            inner
        };
        Error::config(field, reason)
    })
}
