//! Delimited text: one reading per channel, separated by a delimiter,
//! as the Arduino gloves of the extra-fingers paper and
//! the InMoov thesis print them (`0.651,0.402,0.388,0.397,0.440`).
//! The channel names are the caller's: this module sees only how many.

use crate::error::{ErrorKind, WireError};
use crate::text::{Writer, trim};
use core::fmt::Write as _;

/// A delimited-text format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Delimited {
    delimiter: u8,
}

impl Default for Delimited {
    fn default() -> Self {
        Delimited::COMMA
    }
}

impl Delimited {
    /// Comma-separated, as `Serial.print(x); Serial.print(',')` writes.
    pub const COMMA: Delimited = Delimited { delimiter: b',' };
    /// Tab-separated.
    pub const TAB: Delimited = Delimited { delimiter: b'\t' };
    /// Semicolon-separated.
    pub const SEMICOLON: Delimited = Delimited { delimiter: b';' };
    /// Separated by single spaces.
    pub const SPACE: Delimited = Delimited { delimiter: b' ' };

    /// Fields separated by `delimiter`.
    ///
    /// # Errors
    ///
    /// [`ErrorKind::UnexpectedByte`] for a delimiter that can be part of
    /// a number (a digit, sign, point, letter), a line end, or non-ASCII.
    pub fn new(delimiter: u8) -> Result<Self, WireError> {
        let numeric = delimiter.is_ascii_alphanumeric() || matches!(delimiter, b'+' | b'-' | b'.');
        if numeric || matches!(delimiter, b'\r' | b'\n') || !delimiter.is_ascii() {
            return Err(WireError::at(0, ErrorKind::UnexpectedByte(delimiter)));
        }
        Ok(Delimited { delimiter })
    }

    /// The delimiter.
    pub const fn delimiter(self) -> u8 {
        self.delimiter
    }

    /// Decodes a line of exactly `out.len()` readings into `out`. One
    /// trailing delimiter is allowed (sketches often print one after every
    /// value); spaces around fields are ignored. `nan` and `inf` are read
    /// as such (Arduino prints them for a failed float), for the sensor
    /// layer to flag per channel.
    ///
    /// ```
    /// use phalanx_wire::Delimited;
    /// let mut volts = [0.0; 5];
    /// Delimited::COMMA.decode(b"0.651,0.402,0.388,0.397,0.440,\r\n", &mut volts)?;
    /// assert_eq!(volts[0], 0.651);
    /// # Ok::<(), phalanx_wire::WireError>(())
    /// ```
    ///
    /// # Errors
    ///
    /// A [`WireError`] at the field at fault: an empty line, a field that
    /// is not a number, another count of fields than `out.len()` (then
    /// `out` is left as it was only up to the fields read).
    pub fn decode(self, line: &[u8], out: &mut [f64]) -> Result<(), WireError> {
        let (start, mut body) = trim(line);
        if body.is_empty() {
            return Err(WireError::at(start, ErrorKind::Empty));
        }
        if body.len() > 1 && body.last() == Some(&self.delimiter) && self.delimiter != b' ' {
            body = &body[..body.len() - 1];
        }
        let mut got = 0;
        let mut at = start;
        for field in body.split(|&b| b == self.delimiter) {
            let (lead, text) = trim(field);
            let value = core::str::from_utf8(text)
                .ok()
                .filter(|t| !t.is_empty())
                .and_then(|t| t.parse::<f64>().ok())
                .ok_or(WireError::at(at + lead, ErrorKind::NotANumber))?;
            if let Some(slot) = out.get_mut(got) {
                *slot = value;
            }
            got += 1;
            at += field.len() + 1;
        }
        if got != out.len() {
            return Err(WireError::at(
                start,
                ErrorKind::FieldCount {
                    expected: out.len(),
                    got,
                },
            ));
        }
        Ok(())
    }

    /// Encodes `values` as a line ending in `\n`, each value in its
    /// shortest form that reads back exactly; returns the bytes written.
    ///
    /// # Errors
    ///
    /// [`ErrorKind::BufferTooSmall`] when `out` cannot hold the line (25
    /// bytes per value suffice).
    pub fn encode(self, values: &[f64], out: &mut [u8]) -> Result<usize, WireError> {
        let mut w = Writer::new(out);
        for (k, v) in values.iter().enumerate() {
            if k > 0 {
                w.byte(self.delimiter)?;
            }
            // Plain digits at sensor scales, an exponent for the rest
            // (`{}` would print 309 digits for f64::MAX); both read back
            // exactly.
            let plain = *v == 0.0 || (1e-4..1e15).contains(&v.abs()) || !v.is_finite();
            if plain {
                write!(w, "{v}")
            } else {
                write!(w, "{v:e}")
            }
            .map_err(|_| WireError::at(0, ErrorKind::BufferTooSmall))?;
        }
        w.byte(b'\n')?;
        Ok(w.len())
    }

    /// The number of fields of `line` if it is a header, as sketches
    /// print once at start-up (`thumb,index,…`): every field a name of
    /// printable ASCII that is not a number. `None` for anything else.
    pub fn header_fields(self, line: &[u8]) -> Option<usize> {
        let (_, body) = trim(line);
        let mut count = 0;
        for field in body.split(|&b| b == self.delimiter) {
            let (_, name) = trim(field);
            let printable = name.iter().all(|&b| b.is_ascii_graphic() || b == b' ');
            let number = core::str::from_utf8(name).is_ok_and(|t| t.parse::<f64>().is_ok());
            if name.is_empty() || !printable || number {
                return None;
            }
            count += 1;
        }
        Some(count)
    }

    /// Whether `line` is a header ([`Delimited::header_fields`]).
    pub fn is_header(self, line: &[u8]) -> bool {
        self.header_fields(line).is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_inmoov_voltages() {
        let mut v = [0.0; 5];
        Delimited::COMMA
            .decode(b" 0.651, 0.402,0.388 ,0.397,0.440", &mut v)
            .unwrap();
        assert_eq!(v, [0.651, 0.402, 0.388, 0.397, 0.440]);
        let mut v = [0.0; 3];
        Delimited::TAB.decode(b"612\t580\tnan\n", &mut v).unwrap();
        assert_eq!(v[..2], [612.0, 580.0]);
        assert!(v[2].is_nan());
    }

    #[test]
    fn names_the_field_at_fault() {
        let mut v = [0.0; 3];
        let e = Delimited::COMMA.decode(b"1,2,x", &mut v).unwrap_err();
        assert_eq!((e.offset, e.kind), (4, ErrorKind::NotANumber));
        let e = Delimited::COMMA.decode(b"1,,3", &mut v).unwrap_err();
        assert_eq!((e.offset, e.kind), (2, ErrorKind::NotANumber));
        let e = Delimited::COMMA.decode(b"1,2", &mut v).unwrap_err();
        assert_eq!(
            e.kind,
            ErrorKind::FieldCount {
                expected: 3,
                got: 2
            }
        );
        let e = Delimited::COMMA.decode(b"1,2,3,4,5", &mut v).unwrap_err();
        assert_eq!(
            e.kind,
            ErrorKind::FieldCount {
                expected: 3,
                got: 5
            }
        );
        assert_eq!(
            Delimited::COMMA.decode(b"\r\n", &mut v).unwrap_err().kind,
            ErrorKind::Empty
        );
        assert_eq!(
            Delimited::COMMA.decode(b",", &mut v).unwrap_err().kind,
            ErrorKind::NotANumber
        );
    }

    #[test]
    fn round_trips_exactly_and_spots_headers() {
        let values = [0.1, -2.5e-7, 1023.0, f64::MAX, -f64::MIN_POSITIVE, 0.651];
        let mut buf = [0u8; 25 * 6];
        let n = Delimited::SEMICOLON.encode(&values, &mut buf).unwrap();
        let mut back = [0.0; 6];
        Delimited::SEMICOLON.decode(&buf[..n], &mut back).unwrap();
        assert_eq!(back, values);
        assert!(buf[..n].starts_with(b"0.1;-2.5e-7;1023;1.7976931348623157e308;"));
        assert!(Delimited::COMMA.is_header(b"thumb,index,middle\r\n"));
        assert!(!Delimited::COMMA.is_header(b"0.65,0.40,0.39"));
        assert_eq!(
            Delimited::COMMA.header_fields(b"thumb, index-middle,x3 middle\n"),
            Some(3)
        );
        // A name with a number, an empty or unprintable field, or bytes
        // that are not text: not a header.
        for line in [
            &b"thumb,0.5"[..],
            b"thumb,,index",
            b"thumb,\x07",
            b"\xff\xfe",
            b"",
        ] {
            assert_eq!(Delimited::COMMA.header_fields(line), None, "{line:?}");
        }
        assert!(Delimited::new(b'5').is_err() && Delimited::new(b'\n').is_err());
        assert_eq!(Delimited::new(b'|').unwrap().delimiter(), b'|');
    }
}
