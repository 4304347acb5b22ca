//! Why a line was refused, and where.

use core::fmt;

/// A line that could not be decoded, or a value that could not be
/// encoded: what went wrong and the byte offset in the line where it did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WireError {
    /// Byte offset in the line (0 for errors of the line as a whole, and
    /// of encoding).
    pub offset: usize,
    /// What went wrong.
    pub kind: ErrorKind,
}

/// What went wrong with a line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// Nothing but white space.
    Empty,
    /// A byte that has no place here.
    UnexpectedByte(u8),
    /// A key that the format does not define.
    UnknownKey,
    /// A key given twice in one line.
    DuplicateKey,
    /// A key that needs a value has none.
    MissingValue,
    /// A bracketed key without its `)`.
    UnclosedKey,
    /// Info keys and readings in one line.
    MixedPacket,
    /// A number too large for its field.
    Overflow,
    /// A value above the analog maximum the decoder was given: the glove
    /// may use another board (1023 on an AVR, 4095 on an ESP32).
    AboveMaximum {
        /// The value read.
        value: u32,
        /// The maximum allowed.
        max: u32,
    },
    /// A field that is not a number.
    NotANumber,
    /// A flag field that is neither 0 nor 1.
    NotAFlag,
    /// A line with the wrong number of fields.
    FieldCount {
        /// Fields the format has.
        expected: usize,
        /// Fields the line has.
        got: usize,
    },
    /// A value outside what the field can carry (named in the docs of the
    /// encoder that refused it).
    OutOfRange,
    /// The checksum does not match the line.
    Checksum {
        /// The checksum of the bytes received.
        computed: u8,
        /// The checksum the line carries.
        received: u8,
    },
    /// The output buffer is too small for the encoded line.
    BufferTooSmall,
    /// Longer than the framing's maximum line length.
    TooLong,
}

impl WireError {
    pub(crate) const fn at(offset: usize, kind: ErrorKind) -> Self {
        Self { offset, kind }
    }
}

impl fmt::Display for ErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ErrorKind::Empty => f.write_str("empty line"),
            ErrorKind::UnexpectedByte(b) if b.is_ascii_graphic() || b == b' ' => {
                write!(f, "unexpected byte '{}'", b as char)
            }
            ErrorKind::UnexpectedByte(b) => write!(f, "unexpected byte 0x{b:02x}"),
            ErrorKind::UnknownKey => f.write_str("unknown key"),
            ErrorKind::DuplicateKey => f.write_str("key given twice"),
            ErrorKind::MissingValue => f.write_str("key without a value"),
            ErrorKind::UnclosedKey => f.write_str("key without its ')'"),
            ErrorKind::MixedPacket => f.write_str("info keys and readings in one line"),
            ErrorKind::Overflow => f.write_str("number too large"),
            ErrorKind::AboveMaximum { value, max } => write!(
                f,
                "value {value} above the analog maximum {max} (1023 on AVR boards, 4095 on ESP32)"
            ),
            ErrorKind::NotANumber => f.write_str("not a number"),
            ErrorKind::NotAFlag => f.write_str("flag is neither 0 nor 1"),
            ErrorKind::FieldCount { expected, got } => {
                write!(f, "{got} fields where the format has {expected}")
            }
            ErrorKind::OutOfRange => f.write_str("value outside the field's range"),
            ErrorKind::Checksum { computed, received } => write!(
                f,
                "checksum {received:02X} does not match the line's {computed:02X}"
            ),
            ErrorKind::BufferTooSmall => f.write_str("output buffer too small"),
            ErrorKind::TooLong => f.write_str("line longer than the maximum"),
        }
    }
}

impl fmt::Display for WireError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "at byte {}: {}", self.offset, self.kind)
    }
}

impl core::error::Error for WireError {}
