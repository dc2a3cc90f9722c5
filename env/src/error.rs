//! The one error type of the simulator.

/// Everything that can go wrong in `halffold-env`, by category.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A configuration value is out of its allowed range.
    #[error("invalid config: `{field}` {reason}")]
    InvalidConfig {
        /// Dotted path of the offending field, e.g. `cloth.elastic`.
        field: String,
        /// What is allowed, e.g. `must be in (0, inf), got -1`.
        reason: String,
    },
    /// An action component is NaN or infinite.
    #[error("invalid action: component {index} is {value} (actions must be finite)")]
    InvalidAction {
        /// Index of the offending component (0 = x, 1 = y, 2 = z).
        index: usize,
        /// The offending value.
        value: f32,
    },
    /// An action array has the wrong shape.
    #[error("invalid action: {what} must have shape {expected}, got {got}")]
    ActionShape {
        /// Which argument (`action`, `actions`).
        what: &'static str,
        /// The expected shape, e.g. `(3,)`.
        expected: String,
        /// The shape received.
        got: String,
    },
    /// `step` was called on an episode that has ended (or was never reset).
    #[error("the episode has ended: call reset() before step()")]
    EpisodeOver,
    /// A snapshot does not belong to this environment (other config or version).
    #[error("invalid snapshot: {0}")]
    InvalidSnapshot(String),
    /// A config or snapshot could not be parsed.
    #[error("could not parse {what}: {message}")]
    Parse {
        /// What was being parsed (`config`, `snapshot`).
        what: &'static str,
        /// The parser's message.
        message: String,
    },
    /// An error of one environment of a [`crate::Batch`].
    #[error("env {index}: {source}")]
    InEnv {
        /// The environment's index in the batch.
        index: usize,
        /// What went wrong there.
        source: Box<Error>,
    },
}

/// `Result` with the crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// Shorthand for [`Error::InvalidConfig`].
    pub fn config(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::InvalidConfig { field: field.into(), reason: reason.into() }
    }

    /// This error as it happened in env `index` of a batch.
    pub fn in_env(self, index: usize) -> Self {
        Error::InEnv { index, source: Box::new(self) }
    }

    /// The error itself, without the batch index of [`Error::InEnv`].
    pub fn root(&self) -> &Error {
        match self {
            Error::InEnv { source, .. } => source.root(),
            other => other,
        }
    }
}
