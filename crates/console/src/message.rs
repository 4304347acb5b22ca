//! The page's requests: JSON objects with a `type`, read strictly.
//!
//! A message is refused before it is applied when it is longer than
//! [`MAX_MESSAGE_BYTES`], is not JSON, has an unknown type or field, a value
//! of the wrong kind, or a name that is not a plain file name. The name
//! checks run as the fields are read, so a `Request` deserialized by any
//! other way holds checked names too. Values that depend on the hand (an
//! output's limits, an object of the base) are checked by
//! [`crate::Console::handle`].

use crate::calibration::Action;
use crate::console::Mode;
use crate::error::{Error, Result};
use serde::Deserialize;

/// The longest message read from a page, bytes.
pub const MAX_MESSAGE_BYTES: usize = 1024;

/// The longest profile name or object label, characters.
pub const MAX_NAME_CHARS: usize = 64;

/// A request from the page.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Request {
    /// Switch the control mode.
    Mode {
        /// The mode.
        mode: Mode,
    },
    /// Set a manual slider: output `output`'s target, in the output's unit.
    Manual {
        /// The output's number (the `outputs` order of the hello message).
        output: usize,
        /// Its target, inside its electrical limits.
        value: f64,
    },
    /// Choose the object the network mode grasps.
    Object {
        /// The object's label in the knowledge base, at most
        /// [`MAX_NAME_CHARS`] characters.
        #[serde(deserialize_with = "object_label")]
        label: String,
    },
    /// Engage or release the emergency stop.
    Estop {
        /// Engaged: the commands hold.
        engaged: bool,
    },
    /// A button of the calibration flow.
    Calibrate {
        /// Which.
        action: Action,
    },
    /// Save the hand's mapping as a profile.
    Save {
        /// The profile's name: letters, digits, `-` and `_`.
        #[serde(deserialize_with = "profile_name")]
        name: String,
    },
    /// Load a profile saved before.
    Load {
        /// The profile's name.
        #[serde(deserialize_with = "profile_name")]
        name: String,
    },
}

impl Request {
    /// Reads a message.
    ///
    /// # Errors
    ///
    /// [`Error::TooLarge`] beyond [`MAX_MESSAGE_BYTES`], [`Error::BadMessage`]
    /// for anything that is not one of the requests, a profile name that
    /// is not a plain file name included.
    pub fn parse(text: &str) -> Result<Self> {
        if text.len() > MAX_MESSAGE_BYTES {
            return Err(Error::TooLarge {
                len: text.len(),
                max: MAX_MESSAGE_BYTES,
            });
        }
        serde_json::from_str(text).map_err(|e| Error::BadMessage(e.to_string()))
    }
}

/// A profile name, read and checked by [`check_name`].
fn profile_name<'de, D: serde::Deserializer<'de>>(d: D) -> Result<String, D::Error> {
    let name = String::deserialize(d)?;
    check_name(&name).map_err(serde::de::Error::custom)?;
    Ok(name)
}

/// An object label of at most [`MAX_NAME_CHARS`] characters.
fn object_label<'de, D: serde::Deserializer<'de>>(d: D) -> Result<String, D::Error> {
    let label = String::deserialize(d)?;
    if label.chars().count() > MAX_NAME_CHARS {
        return Err(serde::de::Error::custom(format!(
            "an object label of more than {MAX_NAME_CHARS} characters"
        )));
    }
    Ok(label)
}

/// Checks a profile name: 1 to [`MAX_NAME_CHARS`] ASCII letters, digits,
/// `-` or `_`, so that it names a file in the profile folder and nothing
/// else.
///
/// # Errors
///
/// [`Error::Refused`] naming the name.
pub fn check_name(name: &str) -> Result<()> {
    let plain = name
        .bytes()
        .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_');
    if plain && (1..=MAX_NAME_CHARS).contains(&name.len()) {
        Ok(())
    } else {
        Err(crate::error::refused(format!(
            "profile name {:?}: 1 to {MAX_NAME_CHARS} letters, digits, '-' or '_'",
            name.chars().take(MAX_NAME_CHARS).collect::<String>()
        )))
    }
}
