//! Files that users can rely on: one [`Persist`] trait for every saved
//! type (readers, writers, paths), crash-safe [`save`](Persist::save), and
//! one versioned JSON layout, [`Versioned`], for the types saved as JSON.
//!
//! `save` writes to a temporary file in the target's folder, flushes it to
//! disk, and renames it over the target, so a crash or a failed write
//! leaves the old file as it was.

use crate::error::{Error, Result};
use std::fs::{self, File};
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The largest file [`read_limited`] reads, bytes: far above any hand
/// model, far below what would exhaust memory.
pub const MAX_LOAD_BYTES: u64 = 256 << 20;

/// A type with a file format: written to any writer, read from any reader
/// with the checks of its constructor, saved crash-safely and loaded by
/// path.
pub trait Persist: Sized {
    /// The error of reading and writing; file errors arrive through
    /// [`Error`].
    type Error: From<Error>;

    /// Writes the value in its format.
    ///
    /// # Errors
    ///
    /// The writer's errors, as [`Error::Io`].
    fn to_writer<W: Write>(&self, writer: W) -> core::result::Result<(), Self::Error>;

    /// Reads a value written by [`Persist::to_writer`], checked as the
    /// type's constructor checks.
    ///
    /// # Errors
    ///
    /// Malformed or invalid data; [`Error::Io`] for the reader's errors.
    fn from_reader<R: Read>(reader: R) -> core::result::Result<Self, Self::Error>;

    /// Saves to `path`: a temporary file in the same folder, flushed to
    /// disk, then renamed over `path`. On any error the old file is left
    /// as it was and the temporary file is removed.
    ///
    /// # Errors
    ///
    /// [`Error::Io`] naming the path, or the errors of
    /// [`Persist::to_writer`].
    fn save(&self, path: impl AsRef<Path>) -> core::result::Result<(), Self::Error> {
        write_atomically(path.as_ref(), |file| self.to_writer(file))
    }

    /// Loads from `path`.
    ///
    /// # Errors
    ///
    /// [`Error::Io`] naming the path, or the errors of
    /// [`Persist::from_reader`].
    fn load(path: impl AsRef<Path>) -> core::result::Result<Self, Self::Error> {
        let path = path.as_ref();
        let file = File::open(path).map_err(|e| io_error("reading", path, &e))?;
        Self::from_reader(BufReader::new(file))
    }
}

fn io_error(doing: &str, path: &Path, e: &std::io::Error) -> Error {
    Error::Io(format!("{doing} {}: {e}", path.display()))
}

/// Reads a small secret file (a password, a token) of at most `max_bytes`
/// as UTF-8 text. On Unix the file must not be open to its group or to
/// others, as ssh asks of keys.
///
/// # Errors
///
/// The reason, without the file's path (the caller names the file) and
/// never quoting the content: a file that cannot be read, that others may
/// read or change (`PermissionDenied`), longer than `max_bytes` or not
/// UTF-8 (`InvalidData`).
pub fn read_private(path: &Path, max_bytes: u64) -> std::io::Result<String> {
    let file = File::open(path)?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = file.metadata()?.permissions().mode();
        if mode & 0o077 != 0 {
            return Err(std::io::Error::new(
                std::io::ErrorKind::PermissionDenied,
                format!(
                    "mode {:o} lets other users read or change it; chmod 600 it",
                    mode & 0o777
                ),
            ));
        }
    }
    let mut text = String::new();
    file.take(max_bytes.saturating_add(1))
        .read_to_string(&mut text)?;
    if text.len() as u64 > max_bytes {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("longer than {max_bytes} bytes"),
        ));
    }
    Ok(text)
}

/// Reads all of `reader` as UTF-8 text, refusing more than
/// [`MAX_LOAD_BYTES`].
///
/// # Errors
///
/// [`Error::Io`] for a failed read, text that is not UTF-8, or too much
/// of it.
pub fn read_limited<R: Read>(reader: R) -> Result<String> {
    let mut text = String::new();
    reader
        .take(MAX_LOAD_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(|e| Error::Io(e.to_string()))?;
    if text.len() as u64 > MAX_LOAD_BYTES {
        return Err(Error::Io(format!(
            "input longer than {MAX_LOAD_BYTES} bytes"
        )));
    }
    Ok(text)
}

/// Runs `write` on a temporary file beside `path`, then puts it in
/// `path`'s place: the file is flushed and synced before the rename, and
/// the folder after it, so the new content is whole on disk before it
/// replaces the old. On an error the temporary file is removed and `path`
/// is untouched.
///
/// # Errors
///
/// [`Error::Io`] naming the path; the errors of `write`.
pub fn write_atomically<E: From<Error>>(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> core::result::Result<(), E>,
) -> core::result::Result<(), E> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .ok_or_else(|| Error::Io(format!("{}: not a file name", path.display())))?;
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let mut temp_name = std::ffi::OsString::from(".");
    temp_name.push(name);
    temp_name.push(format!(".{}.{n}.tmp", std::process::id()));
    let temp = folder.join(temp_name);

    let result = (|| {
        let file = File::create(&temp).map_err(|e| io_error("writing", &temp, &e))?;
        let mut out = BufWriter::new(file);
        write(&mut out)?;
        let file = out
            .into_inner()
            .map_err(|e| io_error("writing", &temp, e.error()))?;
        file.sync_all()
            .map_err(|e| io_error("writing", &temp, &e))?;
        fs::rename(&temp, path).map_err(|e| io_error("renaming onto", path, &e))?;
        Ok(())
    })();
    if result.is_err() {
        // The temporary file may not exist; either way it must not stay.
        let _ = fs::remove_file(&temp);
        return result;
    }
    // Make the rename itself durable (POSIX keeps it in the folder entry).
    #[cfg(unix)]
    if let Ok(dir) = File::open(&folder) {
        dir.sync_all()
            .map_err(|e| io_error("syncing", &folder, &e))?;
    }
    Ok(())
}

#[cfg(feature = "serde")]
pub use json::{JsonFormat, Versioned};

#[cfg(feature = "serde")]
mod json {
    use super::{Persist, read_limited};
    use crate::error::{Error, Result};
    use std::io::{Read, Write};

    /// The one layout of every file phalanx saves as JSON: the format's
    /// name and version, then the value.
    ///
    /// ```json
    /// { "format": "phalanx-glove/HandMapping", "format_version": 1, "data": { ... } }
    /// ```
    #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
    pub struct Versioned<T> {
        /// Which type the file holds.
        pub format: String,
        /// The layout version of that type.
        pub format_version: u32,
        /// The value.
        pub data: T,
    }

    /// A type saved as JSON in the [`Versioned`] layout. Implementing it
    /// (two constants) gives [`Persist`], with loads checked by the type's
    /// `serde(try_from)` and floats read back bit for bit.
    pub trait JsonFormat: serde::Serialize + serde::de::DeserializeOwned {
        /// The format name written into each file.
        const FORMAT: &'static str;
        /// The layout version this build writes and reads.
        const VERSION: u32;

        /// The value as JSON text.
        ///
        /// # Errors
        ///
        /// [`Error::Parse`] if serialisation fails (it does not for
        /// finite values).
        fn to_json(&self) -> Result<String> {
            let mut out = Vec::new();
            self.to_writer(&mut out)?;
            String::from_utf8(out).map_err(|e| Error::Parse(e.to_string()))
        }

        /// A value from JSON text written by [`JsonFormat::to_json`].
        ///
        /// # Errors
        ///
        /// As [`Persist::from_reader`].
        fn from_json(text: &str) -> Result<Self> {
            Self::from_reader(text.as_bytes())
        }
    }

    #[derive(serde::Deserialize)]
    struct Header {
        format: String,
        format_version: u32,
    }

    impl<T: JsonFormat> Persist for T {
        type Error = Error;

        fn to_writer<W: Write>(&self, writer: W) -> Result<()> {
            let file = Versioned {
                format: T::FORMAT.to_string(),
                format_version: T::VERSION,
                data: self,
            };
            serde_json::to_writer_pretty(writer, &file).map_err(|e| Error::Io(e.to_string()))
        }

        fn from_reader<R: Read>(reader: R) -> Result<Self> {
            let text = read_limited(reader)?;
            let parse = |e: serde_json::Error| Error::Parse(e.to_string());
            let header: Header = serde_json::from_str(&text).map_err(parse)?;
            if header.format != T::FORMAT {
                return Err(Error::FileFormat {
                    expected: T::FORMAT,
                    found: header.format,
                });
            }
            if header.format_version != T::VERSION {
                return Err(Error::FormatVersion {
                    format: T::FORMAT,
                    found: header.format_version,
                    expected: T::VERSION,
                });
            }
            let file: Versioned<T> = serde_json::from_str(&text).map_err(parse)?;
            Ok(file.data)
        }
    }
}

/// Declares the file form of a type that may only be built through its
/// checks: a private struct `$data` holding the listed fields (unknown
/// fields refused, so a misspelt key is an error rather than a default),
/// and `TryFrom<$data>` that builds the type with `load`. With `save;`, the
/// struct is also `Serialize` and `From<$ty>` copies the fields of the same
/// names. The type names it in `#[serde(try_from = "…")]`, plus
/// `into = "…"` with `save;`; the conversion fails with the caller's
/// `Error`. Where serde is optional, put `#[cfg(feature = "serde")]` on the
/// call.
///
/// ```
/// # use phalanx_math::{check, Error};
/// #[derive(Clone, serde::Serialize, serde::Deserialize)]
/// #[serde(try_from = "GainData", into = "GainData")]
/// struct Gain { k: f64 }
///
/// phalanx_math::checked_serde! {
///     Gain as GainData { k: f64 }
///     load(d) => Ok(Gain { k: check::positive("k", d.k)? });
///     save;
/// }
///
/// assert!(serde_json::from_str::<Gain>(r#"{"k": 2.0}"#).is_ok());
/// assert!(serde_json::from_str::<Gain>(r#"{"k": -1.0}"#).is_err());
/// assert!(serde_json::from_str::<Gain>(r#"{"k": 2.0, "kk": 1.0}"#).is_err());
/// ```
#[macro_export]
macro_rules! checked_serde {
    (@load $ty:ident, $data:ident, $d:ident, $load:expr) => {
        impl TryFrom<$data> for $ty {
            type Error = Error;
            fn try_from($d: $data) -> ::core::result::Result<Self, Error> {
                $load
            }
        }
    };
    (
        $ty:ident as $data:ident {
            $($(#[$fattr:meta])* $field:ident : $fty:ty),* $(,)?
        }
        load($d:ident) => $load:expr;
        save;
    ) => {
        #[derive(serde::Serialize, serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct $data {
            $($(#[$fattr])* $field: $fty),*
        }
        $crate::checked_serde!(@load $ty, $data, $d, $load);
        impl From<$ty> for $data {
            fn from(value: $ty) -> Self {
                Self { $($field: value.$field),* }
            }
        }
    };
    (
        $ty:ident as $data:ident {
            $($(#[$fattr:meta])* $field:ident : $fty:ty),* $(,)?
        }
        load($d:ident) => $load:expr;
    ) => {
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct $data {
            $($(#[$fattr])* $field: $fty),*
        }
        $crate::checked_serde!(@load $ty, $data, $d, $load);
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Writes half of its text, then fails: a disk that filled up.
    struct Failing(&'static str);

    impl Persist for Failing {
        type Error = Error;
        fn to_writer<W: Write>(&self, mut writer: W) -> Result<()> {
            let half = &self.0.as_bytes()[..self.0.len() / 2];
            writer
                .write_all(half)
                .map_err(|e| Error::Io(e.to_string()))?;
            Err(Error::Io("no space left on device".into()))
        }
        fn from_reader<R: Read>(reader: R) -> Result<Self> {
            read_limited(reader).map(|_| Failing(""))
        }
    }

    struct Text(String);

    impl Persist for Text {
        type Error = Error;
        fn to_writer<W: Write>(&self, mut writer: W) -> Result<()> {
            writer
                .write_all(self.0.as_bytes())
                .map_err(|e| Error::Io(e.to_string()))
        }
        fn from_reader<R: Read>(reader: R) -> Result<Self> {
            read_limited(reader).map(Text)
        }
    }

    fn folder(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("phalanx-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_failed_save_leaves_the_old_file_and_no_temporary() {
        let dir = folder("persist");
        let path = dir.join("calibration.json");
        Text("the old calibration".into()).save(&path).unwrap();
        let failed = Failing("a new calibration, half written").save(&path);
        assert!(matches!(failed, Err(Error::Io(ref m)) if m.contains("no space")));
        assert_eq!(Text::load(&path).unwrap().0, "the old calibration");
        let left: Vec<_> = fs::read_dir(&dir).unwrap().collect();
        assert_eq!(left.len(), 1, "{left:?}");
        // A save that succeeds replaces the file whole.
        Text("the new one".into()).save(&path).unwrap();
        assert_eq!(Text::load(&path).unwrap().0, "the new one");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn missing_files_and_folders_name_the_path() {
        let dir = folder("missing");
        let nowhere = dir.join("no").join("such.json");
        assert!(matches!(Text::load(&nowhere), Err(Error::Io(ref m)) if m.contains("such.json")));
        assert!(
            matches!(Text("x".into()).save(&nowhere), Err(Error::Io(ref m)) if m.contains("such.json"))
        );
        assert!(Text("x".into()).save(&dir).is_err() || dir.is_dir());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[cfg(feature = "serde")]
    #[test]
    fn versioned_json_checks_format_and_version() {
        #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
        struct Gains {
            kp: f64,
        }
        impl JsonFormat for Gains {
            const FORMAT: &'static str = "test/Gains";
            const VERSION: u32 = 2;
        }
        let g = Gains { kp: 0.1 + 0.2 };
        let json = g.to_json().unwrap();
        assert!(json.contains("\"format\": \"test/Gains\""));
        assert_eq!(Gains::from_json(&json).unwrap(), g); // bit for bit
        let old = json.replace("\"format_version\": 2", "\"format_version\": 1");
        assert!(matches!(
            Gains::from_json(&old),
            Err(Error::FormatVersion {
                found: 1,
                expected: 2,
                ..
            })
        ));
        let other = json.replace("test/Gains", "test/Other");
        assert!(matches!(
            Gains::from_json(&other),
            Err(Error::FileFormat { .. })
        ));
        assert!(matches!(Gains::from_json("{"), Err(Error::Parse(_))));
    }
}
