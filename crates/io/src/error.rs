//! The one error type of `phalanx-io`.
//!
//! A variant that prints the error beneath it holds it as a plain field,
//! not as its `source`: a report that walks the chain (anyhow's `{:#}`)
//! would print it twice.

use phalanx_wire::WireError;

/// Everything that can go wrong in `phalanx-io`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A setting is outside the values it can take.
    #[error("{name} = {value:?} is invalid: {reason}")]
    InvalidParameter {
        /// Name of the setting.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What it should have been.
        reason: &'static str,
    },

    /// A value was NaN or infinite.
    #[error("{what}[{index}] is not finite ({value:?})")]
    NonFinite {
        /// Which input held it.
        what: &'static str,
        /// Its position in that input (0 for a single value).
        index: usize,
        /// The value.
        value: f64,
    },

    /// An input of the wrong length.
    #[error("{what}: expected length {expected}, got {got}")]
    LengthMismatch {
        /// Which input.
        what: &'static str,
        /// Length it should have had.
        expected: usize,
        /// Length it had.
        got: usize,
    },

    /// A size asked for more than its cap; refused before allocating.
    #[error("{what}: {requested} requested, more than the cap of {cap}")]
    TooLarge {
        /// What would have been allocated.
        what: &'static str,
        /// The size asked for (saturated at `u128::MAX` on overflow).
        requested: u128,
        /// The largest size accepted.
        cap: usize,
    },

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

    /// A glove or servo line that does not decode.
    #[error(transparent)]
    Wire(#[from] WireError),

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

    /// From phalanx-math (saved files).
    #[error(transparent)]
    Math(#[from] phalanx_math::Error),

    /// From phalanx-glove (mappings).
    #[error(transparent)]
    Glove(#[from] phalanx_glove::Error),

    /// Reading or writing failed.
    #[error("{context}: {error}")]
    Io {
        /// What was being done.
        context: String,
        /// What the system said.
        error: std::io::Error,
    },
}

phalanx_math::impl_from_invalid!(Error);

impl Error {
    pub(crate) fn io(context: impl Into<String>) -> impl FnOnce(std::io::Error) -> Error {
        let context = context.into();
        move |error| Error::Io { context, error }
    }
}

/// `Result` with this crate's [`Error`].
pub type Result<T, E = Error> = core::result::Result<T, E>;
