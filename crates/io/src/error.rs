//! The one error type of `phalanx-io`.
//!
//! A variant that prints the error beneath it holds it as a plain field,
//! not as its `source`: a report that walks the chain (anyhow's `{:#}`)
//! would print it twice.

use phalanx_wire::WireError;

phalanx_math::error_enum! {
    /// Everything that can go wrong in `phalanx-io`.
    #[derive(Debug, thiserror::Error)]
    #[non_exhaustive]
    pub enum Error {
        /// A channel name the glove format does not know.
        #[error("unknown channel {name:?} for the {format} format: {hint}")]
        UnknownChannel {
            /// The name given.
            name: String,
            /// The format.
            format: &'static str,
            /// What names the format has.
            hint: &'static str,
        },

        /// A line of a session file or a stream that does not decode.
        #[error("line {line}: {error}")]
        Line {
            /// The line number (1-based) in its file or stream.
            line: u64,
            /// Why, and at which byte.
            error: WireError,
        },

        /// A session file that is not one.
        #[error("session file, line {line}: {reason}")]
        Session {
            /// The line number (1-based).
            line: u64,
            /// What is wrong.
            reason: String,
        },

        /// The serial port could not be opened or configured.
        #[error("serial port {port}: {error}")]
        Serial {
            /// The port's path.
            port: String,
            /// What the system said.
            error: serialport::Error,
        },

        /// A profile that cannot be used, by its name or path, and why.
        #[error("profile {profile}: {error}")]
        Profile {
            /// The name or path given.
            profile: String,
            /// Why.
            error: Box<Error>,
        },

        /// A setting of a profile that cannot be used.
        #[error("{key}: {reason}")]
        Setting {
            /// Where it is: `glove.baud`, `hand.preset`.
            key: String,
            /// What is wrong with it.
            reason: String,
        },

        /// Text that does not parse as what it should hold.
        #[error("{0}")]
        Parse(String),

        /// The servo board's thread is gone ([`crate::ServoThread`]): why.
        #[error("servo board: {0}")]
        BoardStopped(&'static str),

        /// Reading or writing failed.
        #[error("{context}: {error}")]
        Io {
            /// What was being done.
            context: String,
            /// What the system said.
            error: std::io::Error,
        },
    }
    wraps {
        /// A glove or servo line that does not decode.
        Wire(WireError),
        /// From phalanx-math (saved files).
        Math(phalanx_math::Error),
        /// From phalanx-glove (mappings).
        Glove(phalanx_glove::Error),
    }
}

impl Error {
    pub(crate) fn io(context: impl Into<String>) -> impl FnOnce(std::io::Error) -> Error {
        let context = context.into();
        move |error| Error::Io { context, error }
    }
}

/// `Result` with this crate's [`Error`].
pub type Result<T, E = Error> = core::result::Result<T, E>;
