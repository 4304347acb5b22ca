//! CDR, the encoding ROS 2 messages travel in: OMG CDR (XCDR version 1),
//! little endian, as rmw_zenoh and the DDS layers send it. A message is a
//! 4-byte encapsulation header, then its fields in declaration order, each
//! primitive aligned to its own size counted from the end of the header;
//! a string is a `u32` length that counts its terminating NUL, the bytes
//! and the NUL; a sequence is a `u32` count and the elements.
//!
//! [`Reader`] trusts nothing: every length is checked against the bytes
//! left before anything is allocated, so a hostile count cannot make it
//! reserve more memory than the message itself occupies.

use crate::error::{Error, Result};

/// The encapsulation header of little-endian plain CDR.
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Writes one CDR message.
#[derive(Debug, Clone)]
pub struct Writer {
    buf: Vec<u8>,
}

impl Default for Writer {
    fn default() -> Self {
        Self::new()
    }
}

impl Writer {
    /// An empty message: the header only.
    pub fn new() -> Self {
        Self {
            buf: CDR_LE.to_vec(),
        }
    }

    /// Pads with zeros to a multiple of `n` bytes after the header.
    fn align(&mut self, n: usize) {
        while !(self.buf.len() - CDR_LE.len()).is_multiple_of(n) {
            self.buf.push(0);
        }
    }

    /// A `u8` (`byte`, `uint8`, `char`).
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }

    /// An `int32`.
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A `uint32`.
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A `float64`.
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A sequence length, refused past `u32::MAX`.
    pub(crate) fn count(&mut self, what: &'static str, n: usize) -> Result<()> {
        let n = u32::try_from(n).map_err(|_| Error::TooLarge {
            what,
            requested: n as u128,
            cap: u32::MAX as usize,
        })?;
        self.u32(n);
        Ok(())
    }

    /// A `string`.
    ///
    /// # Errors
    ///
    /// [`Error::BadName`] for a string holding a NUL (CDR strings end at
    /// the first); [`Error::TooLarge`] past 4 GiB.
    pub fn string(&mut self, s: &str) -> Result<()> {
        if s.contains('\0') {
            return Err(Error::BadName {
                what: "CDR string",
                name: s.escape_debug().to_string(),
                reason: "holds a NUL byte",
            });
        }
        self.count("CDR string", s.len() + 1)?;
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
        Ok(())
    }

    /// A `string[]`.
    ///
    /// # Errors
    ///
    /// As [`Writer::string`].
    pub fn strings<S: AsRef<str>>(&mut self, items: &[S]) -> Result<()> {
        self.count("CDR string sequence", items.len())?;
        items.iter().try_for_each(|s| self.string(s.as_ref()))
    }

    /// A `float64[]`.
    ///
    /// # Errors
    ///
    /// [`Error::TooLarge`] past `u32::MAX` elements.
    pub fn f64s(&mut self, items: &[f64]) -> Result<()> {
        self.count("CDR float64 sequence", items.len())?;
        for &v in items {
            self.f64(v);
        }
        Ok(())
    }

    /// The message's bytes.
    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

/// Reads one CDR message, checking every length against the bytes left.
#[derive(Debug, Clone)]
pub struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
    what: &'static str,
}

impl<'a> Reader<'a> {
    /// A reader of `buf`, a message of type `what` (for errors).
    ///
    /// # Errors
    ///
    /// [`Error::Malformed`] unless `buf` starts with the little-endian
    /// header [`CDR_LE`] (the options bytes may be anything).
    pub fn new(buf: &'a [u8], what: &'static str) -> Result<Self> {
        if buf.len() < 4 || buf[..2] != CDR_LE[..2] {
            return Err(Error::Malformed {
                what,
                at: 0,
                reason: "not little-endian plain CDR (header 00 01)",
            });
        }
        Ok(Self { buf, at: 4, what })
    }

    /// An error at the current position.
    pub(crate) fn malformed(&self, reason: &'static str) -> Error {
        Error::Malformed {
            what: self.what,
            at: self.at,
            reason,
        }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.buf.len())
            .ok_or_else(|| self.malformed("cut short"))?;
        let bytes = &self.buf[self.at..end];
        self.at = end;
        Ok(bytes)
    }

    fn align(&mut self, n: usize) -> Result<()> {
        let pad = (n - (self.at - CDR_LE.len()) % n) % n;
        self.take(pad).map(|_| ())
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N]> {
        self.align(N)?;
        let mut out = [0; N];
        out.copy_from_slice(self.take(N)?);
        Ok(out)
    }

    /// A `u8`.
    ///
    /// # Errors
    ///
    /// [`Error::Malformed`] at the end of the message.
    pub fn u8(&mut self) -> Result<u8> {
        Ok(self.take(1)?[0])
    }

    /// An `int32`.
    ///
    /// # Errors
    ///
    /// [`Error::Malformed`] when cut short.
    pub fn i32(&mut self) -> Result<i32> {
        self.array().map(i32::from_le_bytes)
    }

    /// A `uint32`.
    ///
    /// # Errors
    ///
    /// [`Error::Malformed`] when cut short.
    pub fn u32(&mut self) -> Result<u32> {
        self.array().map(u32::from_le_bytes)
    }

    /// A `float64`.
    ///
    /// # Errors
    ///
    /// [`Error::Malformed`] when cut short.
    pub fn f64(&mut self) -> Result<f64> {
        self.array().map(f64::from_le_bytes)
    }

    /// A sequence count, refused when `count` elements of at least
    /// `least` bytes each cannot fit in what is left.
    pub(crate) fn count(&mut self, least: usize) -> Result<usize> {
        let n = self.u32()? as usize;
        if n.saturating_mul(least) > self.buf.len() - self.at {
            return Err(self.malformed("a count past the end of the message"));
        }
        Ok(n)
    }

    /// A `string`.
    ///
    /// # Errors
    ///
    /// [`Error::Malformed`] when cut short, without its NUL, holding
    /// another NUL, or not UTF-8.
    pub fn string(&mut self) -> Result<String> {
        let n = self.count(1)?;
        if n == 0 {
            return Err(self.malformed("a string length of 0 (it counts the NUL)"));
        }
        let bytes = self.take(n)?;
        let (text, nul) = bytes.split_at(n - 1);
        if nul != [0] || text.contains(&0) {
            return Err(self.malformed("a string not ended by its one NUL"));
        }
        core::str::from_utf8(text)
            .map(str::to_owned)
            .map_err(|_| self.malformed("a string that is not UTF-8"))
    }

    /// A `string[]`.
    ///
    /// # Errors
    ///
    /// As [`Reader::string`]; a count past the end.
    pub fn strings(&mut self) -> Result<Vec<String>> {
        // Each string takes at least its length and its NUL.
        let n = self.count(5)?;
        (0..n).map(|_| self.string()).collect()
    }

    /// A `float64[]`.
    ///
    /// # Errors
    ///
    /// [`Error::Malformed`] when cut short or for a count past the end.
    pub fn f64s(&mut self) -> Result<Vec<f64>> {
        let n = self.count(8)?;
        (0..n).map(|_| self.f64()).collect()
    }

    /// Checks that the message has been read to its end (trailing padding
    /// of up to 7 zero bytes allowed).
    ///
    /// # Errors
    ///
    /// [`Error::Malformed`] for anything else left over.
    pub fn finish(self) -> Result<()> {
        let rest = &self.buf[self.at..];
        if rest.len() < 8 && rest.iter().all(|&b| b == 0) {
            Ok(())
        } else {
            Err(self.malformed("bytes left after the message"))
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn alignment_counts_from_after_the_header() {
        let mut w = Writer::new();
        w.u8(7);
        w.f64(1.0);
        w.string("ab").unwrap();
        let bytes = w.finish();
        // header | 07 + 7 pad | 1.0 | len 3 | 'a' 'b' NUL
        let mut want = vec![0x00, 0x01, 0x00, 0x00, 0x07, 0, 0, 0, 0, 0, 0, 0];
        want.extend_from_slice(&[0, 0, 0, 0, 0, 0, 0xF0, 0x3F]);
        want.extend_from_slice(&[3, 0, 0, 0, b'a', b'b', 0]);
        assert_eq!(bytes, want);
        let mut r = Reader::new(&bytes, "test").unwrap();
        assert_eq!(r.u8().unwrap(), 7);
        assert_eq!(r.f64().unwrap(), 1.0);
        assert_eq!(r.string().unwrap(), "ab");
        r.finish().unwrap();
    }

    #[test]
    fn hostile_bytes_are_refused() {
        assert!(Reader::new(&[0x00, 0x00, 0, 0], "t").is_err()); // big endian
        assert!(Reader::new(&[0x00], "t").is_err());
        // A count of four billion doubles in a 12-byte message.
        let huge = [0x00, 0x01, 0, 0, 0xFF, 0xFF, 0xFF, 0xFF, 0, 0, 0, 0];
        assert!(matches!(
            Reader::new(&huge, "t").unwrap().f64s(),
            Err(Error::Malformed { at: 8, .. })
        ));
        let strings = [0x00, 0x01, 0, 0, 0xFF, 0xFF, 0xFF, 0x0F];
        assert!(Reader::new(&strings, "t").unwrap().strings().is_err());
        // A string without its NUL, one with two, one of length 0.
        for body in [
            &[2u8, 0, 0, 0, b'a', b'b'][..],
            &[3, 0, 0, 0, b'a', 0, 0],
            &[0, 0, 0, 0],
        ] {
            let mut m = CDR_LE.to_vec();
            m.extend_from_slice(body);
            assert!(Reader::new(&m, "t").unwrap().string().is_err(), "{body:?}");
        }
        let mut w = Writer::new();
        assert!(w.string("a\0b").is_err());
        // Leftover bytes.
        let mut w = Writer::new();
        w.u32(1);
        let mut m = w.finish();
        m.extend_from_slice(&[1, 2, 3]);
        let mut r = Reader::new(&m, "t").unwrap();
        r.u32().unwrap();
        assert!(r.finish().is_err());
    }

    proptest! {
        #[test]
        fn what_is_written_reads_back(
            text in "[^\0]{0,40}",
            values in proptest::collection::vec(proptest::num::f64::ANY, 0..20),
            names in proptest::collection::vec("[a-z_]{0,12}", 0..8),
            lead in proptest::num::u8::ANY,
        ) {
            let mut w = Writer::new();
            w.u8(lead);
            w.string(&text).unwrap();
            w.f64s(&values).unwrap();
            w.strings(&names).unwrap();
            let bytes = w.finish();
            let mut r = Reader::new(&bytes, "t").unwrap();
            prop_assert_eq!(r.u8().unwrap(), lead);
            prop_assert_eq!(r.string().unwrap(), text);
            let back = r.f64s().unwrap();
            prop_assert_eq!(back.len(), values.len());
            for (a, b) in back.iter().zip(&values) {
                prop_assert_eq!(a.to_bits(), b.to_bits());
            }
            prop_assert_eq!(r.strings().unwrap(), names);
            r.finish().unwrap();
        }

        #[test]
        fn any_bytes_read_without_panic(bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..64)) {
            let mut m = CDR_LE.to_vec();
            m.extend_from_slice(&bytes);
            // Whatever decodes fits in the bytes it came from.
            let mut r = Reader::new(&m, "t").unwrap();
            if let Ok(names) = r.strings() {
                prop_assert!(names.iter().map(|s| 5 + s.len()).sum::<usize>() <= m.len());
            }
            if let Ok(values) = r.f64s() {
                prop_assert!(8 * values.len() <= m.len());
            }
        }
    }
}
