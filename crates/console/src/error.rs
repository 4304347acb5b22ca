//! Errors of the console: what a page asked that was refused, and what the
//! layers below reported.

/// A refused request or a failed step, with the value that caused it.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A message longer than [`crate::MAX_MESSAGE_BYTES`].
    #[error("a message of {len} bytes; at most {max} are read")]
    TooLarge {
        /// Its length.
        len: usize,
        /// The most accepted.
        max: usize,
    },
    /// A message that is not one of the requests (bad JSON, an unknown
    /// type or field, a value of the wrong kind).
    #[error("message refused: {0}")]
    BadMessage(String),
    /// A value outside what its target allows.
    #[error("{what} = {value:?}: {allowed}")]
    OutOfRange {
        /// What the value is for.
        what: String,
        /// The value as sent.
        value: f64,
        /// What is allowed.
        allowed: String,
    },
    /// A request the console's state does not allow now.
    #[error("{0}")]
    Refused(String),
    /// From the hand mapping.
    #[error(transparent)]
    Glove(#[from] phalanx_glove::Error),
    /// From the glove calibration.
    #[error(transparent)]
    Sensors(#[from] phalanx_sensors::Error),
    /// From the live pipeline.
    #[error(transparent)]
    Io(#[from] phalanx_io::Error),
    /// From the grasp knowledge base.
    #[error(transparent)]
    Grasp(#[from] phalanx_grasp::Error),
    /// From saving or loading a file.
    #[error(transparent)]
    Math(#[from] phalanx_math::Error),
    /// From the robot hand's retargeter.
    #[error(transparent)]
    Retarget(#[from] phalanx_retarget::Error),
    /// From the robot hand's kinematics.
    #[error(transparent)]
    Kinematics(#[from] phalanx_kinematics::Error),
    /// The server's sockets, runtime or files (feature `server`).
    #[error("{context}: {error}")]
    Server {
        /// What was being done.
        context: &'static str,
        /// What the system said.
        error: std::io::Error,
    },
}

/// The console's result.
pub type Result<T, E = Error> = core::result::Result<T, E>;

pub(crate) fn refused(message: impl Into<String>) -> Error {
    Error::Refused(message.into())
}
