//! Reading and writing the ASCII pieces every format shares, without
//! allocating: unsigned integers, trimmed lines, and a writer into a
//! caller's buffer.

use crate::error::{ErrorKind, WireError};

/// The line without trailing `\r`, `\n`, spaces or tabs, and the offset
/// of its first byte after leading spaces and tabs.
pub(crate) fn trim(line: &[u8]) -> (usize, &[u8]) {
    let blank = |b: &u8| matches!(b, b' ' | b'\t' | b'\r' | b'\n');
    let start = line.iter().position(|b| !blank(b)).unwrap_or(line.len());
    let end = line
        .iter()
        .rposition(|b| !blank(b))
        .map_or(start, |e| e + 1);
    (start, &line[start..end])
}

/// The unsigned decimal at the start of `bytes`: its value and length.
/// `Ok(None)` when `bytes` does not start with a digit.
pub(crate) fn leading_u32(bytes: &[u8], offset: usize) -> Result<Option<(u32, usize)>, WireError> {
    // One pass; ten digits and a u64 accumulator cannot overflow before
    // the check.
    let mut value: u64 = 0;
    let mut n = 0;
    while let Some(&b) = bytes.get(n) {
        let d = b.wrapping_sub(b'0');
        if d > 9 {
            break;
        }
        value = value * 10 + u64::from(d);
        n += 1;
        if value > u64::from(u32::MAX) {
            return Err(WireError::at(offset, ErrorKind::Overflow));
        }
    }
    Ok((n > 0).then_some((value as u32, n)))
}

/// A whole field as an unsigned decimal.
pub(crate) fn field_u32(field: &[u8], offset: usize) -> Result<u32, WireError> {
    match leading_u32(field, offset)? {
        Some((v, n)) if n == field.len() => Ok(v),
        Some((_, n)) => Err(WireError::at(offset + n, ErrorKind::NotANumber)),
        None => Err(WireError::at(offset, ErrorKind::NotANumber)),
    }
}

/// Writes ASCII into a caller's buffer; every write checks the room left.
pub(crate) struct Writer<'a> {
    buf: &'a mut [u8],
    len: usize,
}

impl<'a> Writer<'a> {
    pub(crate) fn new(buf: &'a mut [u8]) -> Self {
        Self { buf, len: 0 }
    }

    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// The bytes written so far.
    pub(crate) fn written(&self) -> &[u8] {
        &self.buf[..self.len]
    }

    pub(crate) fn bytes(&mut self, bytes: &[u8]) -> Result<(), WireError> {
        let end = self.len + bytes.len();
        let room = self
            .buf
            .get_mut(self.len..end)
            .ok_or(WireError::at(0, ErrorKind::BufferTooSmall))?;
        room.copy_from_slice(bytes);
        self.len = end;
        Ok(())
    }

    pub(crate) fn byte(&mut self, b: u8) -> Result<(), WireError> {
        self.bytes(&[b])
    }

    pub(crate) fn u32(&mut self, mut v: u32) -> Result<(), WireError> {
        let mut digits = [0u8; 10];
        let mut i = digits.len();
        loop {
            i -= 1;
            digits[i] = b'0' + (v % 10) as u8;
            v /= 10;
            if v == 0 {
                break;
            }
        }
        self.bytes(&digits[i..])
    }

    /// Two upper-case hexadecimal digits.
    pub(crate) fn hex2(&mut self, v: u8) -> Result<(), WireError> {
        const HEX: &[u8; 16] = b"0123456789ABCDEF";
        self.bytes(&[HEX[usize::from(v >> 4)], HEX[usize::from(v & 0xf)]])
    }
}

impl core::fmt::Write for Writer<'_> {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        self.bytes(s.as_bytes()).map_err(|_| core::fmt::Error)
    }
}

/// The value of two hexadecimal digits (either case).
pub(crate) fn parse_hex2(bytes: &[u8], offset: usize) -> Result<u8, WireError> {
    let digit = |i: usize| {
        let b = bytes[i];
        (b as char)
            .to_digit(16)
            .map(|d| d as u8)
            .ok_or(WireError::at(offset + i, ErrorKind::UnexpectedByte(b)))
    };
    if bytes.len() != 2 {
        return Err(WireError::at(offset, ErrorKind::NotANumber));
    }
    Ok(digit(0)? << 4 | digit(1)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trims_line_ends_and_reports_the_start() {
        assert_eq!(trim(b"  A10\r\n"), (2, &b"A10"[..]));
        assert_eq!(trim(b"\r\n"), (2, &b""[..]));
        assert_eq!(trim(b""), (0, &b""[..]));
    }

    #[test]
    fn integers_overflow_to_an_error() {
        assert_eq!(leading_u32(b"4294967295x", 0), Ok(Some((u32::MAX, 10))));
        assert_eq!(
            leading_u32(b"4294967296", 3),
            Err(WireError::at(3, ErrorKind::Overflow))
        );
        assert_eq!(leading_u32(b"x", 0), Ok(None));
    }

    #[test]
    fn writer_refuses_to_overrun() {
        let mut buf = [0u8; 4];
        let mut w = Writer::new(&mut buf);
        w.u32(1234).unwrap();
        assert_eq!(w.written(), b"1234");
        assert_eq!(w.byte(b'x').unwrap_err().kind, ErrorKind::BufferTooSmall);
        assert_eq!(w.len(), 4);
    }

    #[test]
    fn hex_round_trips() {
        let mut buf = [0u8; 2];
        for v in 0..=255u8 {
            let mut w = Writer::new(&mut buf);
            w.hex2(v).unwrap();
            assert_eq!(parse_hex2(&buf, 0), Ok(v));
        }
        assert!(parse_hex2(b"G0", 0).is_err());
    }
}
