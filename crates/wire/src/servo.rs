//! The servo-bridge line protocol: the host sends one line per frame with
//! every servo's pulse width, the board answers each with an
//! acknowledgement. Designed here for a microcontroller between phalanx
//! and the servos (docs/hardware.md).
//!
//! ```text
//! host → board   P<seq>:<µs>,<µs>,…*<XX>\n    P17:1500,1500,900*55
//! board → host   A<seq>\n                     A17           applied
//!                N<seq>:<reason>\n            N17:3         refused, nothing moved
//! ```
//!
//! `seq` counts frames from 0 to 65535 and wraps; `µs` are pulse widths
//! in whole microseconds, 1 to [`MAX_CHANNELS`] of them; `XX` is the XOR of
//! every byte from `P` up to the last digit before `*`, as two
//! hexadecimal digits (NMEA's checksum). A board applies a frame whole or
//! not at all: a line with a bad checksum, format, channel count or a
//! pulse outside the board's limits is refused with a [`NackReason`] and
//! the servos keep their last pulses.

use crate::error::{ErrorKind, WireError};
use crate::text::{Writer, field_u32, leading_u32, parse_hex2, trim};

/// The most channels in one frame (a PCA9685 board has 16).
pub const MAX_CHANNELS: usize = 16;

/// The longest frame line: `P65535:` + 16 × `65535,` + `*XX\n`.
pub const MAX_FRAME_LINE: usize = 7 + MAX_CHANNELS * 6 + 3;

/// One frame of pulse widths, microseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct PulseFrame {
    seq: u16,
    pulses: [u16; MAX_CHANNELS],
    len: usize,
}

impl PulseFrame {
    /// A frame of `pulses_us`, one per channel from channel 0.
    ///
    /// # Errors
    ///
    /// [`ErrorKind::FieldCount`] for no pulses or more than
    /// [`MAX_CHANNELS`].
    pub fn new(seq: u16, pulses_us: &[u16]) -> Result<Self, WireError> {
        if pulses_us.is_empty() || pulses_us.len() > MAX_CHANNELS {
            return Err(WireError::at(
                0,
                ErrorKind::FieldCount {
                    expected: MAX_CHANNELS,
                    got: pulses_us.len(),
                },
            ));
        }
        let mut pulses = [0; MAX_CHANNELS];
        pulses[..pulses_us.len()].copy_from_slice(pulses_us);
        Ok(Self {
            seq,
            pulses,
            len: pulses_us.len(),
        })
    }

    /// The sequence number.
    pub const fn seq(&self) -> u16 {
        self.seq
    }

    /// The pulse widths, microseconds, channel 0 first.
    pub fn pulses(&self) -> &[u16] {
        &self.pulses[..self.len]
    }

    /// The first channel whose pulse lies outside `limits[channel]`
    /// (inclusive `(min, max)` microseconds), or outside every limit when
    /// `limits` has fewer entries than the frame has channels.
    pub fn first_outside(&self, limits: &[(u16, u16)]) -> Option<usize> {
        self.pulses()
            .iter()
            .enumerate()
            .find(|&(k, &p)| limits.get(k).is_none_or(|&(lo, hi)| p < lo || p > hi))
            .map(|(k, _)| k)
    }

    /// Encodes the frame with its checksum and `\n`; returns the bytes
    /// written (at most [`MAX_FRAME_LINE`]).
    ///
    /// ```
    /// use phalanx_wire::servo::PulseFrame;
    /// let mut buf = [0u8; phalanx_wire::servo::MAX_FRAME_LINE];
    /// let n = PulseFrame::new(17, &[1500, 1500, 900])?.encode(&mut buf)?;
    /// assert_eq!(&buf[..n], b"P17:1500,1500,900*55\n");
    /// # Ok::<(), phalanx_wire::WireError>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`ErrorKind::BufferTooSmall`] when `out` is too short.
    pub fn encode(&self, out: &mut [u8]) -> Result<usize, WireError> {
        let mut w = Writer::new(out);
        w.byte(b'P')?;
        w.u32(u32::from(self.seq))?;
        w.byte(b':')?;
        for (k, &p) in self.pulses().iter().enumerate() {
            if k > 0 {
                w.byte(b',')?;
            }
            w.u32(u32::from(p))?;
        }
        let sum = checksum(w.written());
        w.byte(b'*')?;
        w.hex2(sum)?;
        w.byte(b'\n')?;
        Ok(w.len())
    }

    /// Decodes a frame line, as the board reads it.
    ///
    /// ```
    /// use phalanx_wire::servo::PulseFrame;
    /// let frame = PulseFrame::new(7, &[1500, 900])?;
    /// let mut line = [0u8; 64];
    /// let n = frame.encode(&mut line)?;
    /// assert_eq!(PulseFrame::decode(&line[..n])?, frame);
    /// line[2] ^= 1; // one flipped bit: the checksum refuses it
    /// assert!(PulseFrame::decode(&line[..n]).is_err());
    /// # Ok::<(), phalanx_wire::WireError>(())
    /// ```
    ///
    /// # Errors
    ///
    /// A [`WireError`] at the byte at fault; [`NackReason::of`] says
    /// which refusal to send back.
    pub fn decode(line: &[u8]) -> Result<Self, WireError> {
        let (start, body) = trim(line);
        if body.is_empty() {
            return Err(WireError::at(start, ErrorKind::Empty));
        }
        let star = body
            .iter()
            .rposition(|&b| b == b'*')
            .ok_or(WireError::at(start + body.len(), ErrorKind::MissingValue))?;
        let (payload, sum) = (&body[..star], &body[star + 1..]);
        let received = parse_hex2(sum, start + star + 1)?;
        let computed = checksum(payload);
        if computed != received {
            return Err(WireError::at(
                start + star + 1,
                ErrorKind::Checksum { computed, received },
            ));
        }
        if payload.first() != Some(&b'P') {
            return Err(WireError::at(start, ErrorKind::UnknownKey));
        }
        let colon = payload
            .iter()
            .position(|&b| b == b':')
            .ok_or(WireError::at(start + 1, ErrorKind::MissingValue))?;
        let seq = field_u16(&payload[1..colon], start + 1)?;
        let mut pulses = [0u16; MAX_CHANNELS];
        let mut len = 0;
        let mut at = start + colon + 1;
        for field in payload[colon + 1..].split(|&b| b == b',') {
            let p = field_u16(field, at)?;
            if let Some(slot) = pulses.get_mut(len) {
                *slot = p;
            }
            len += 1;
            at += field.len() + 1;
        }
        if len > MAX_CHANNELS {
            return Err(WireError::at(
                start + colon + 1,
                ErrorKind::FieldCount {
                    expected: MAX_CHANNELS,
                    got: len,
                },
            ));
        }
        Ok(Self { seq, pulses, len })
    }
}

fn field_u16(field: &[u8], offset: usize) -> Result<u16, WireError> {
    let v = field_u32(field, offset)?;
    u16::try_from(v).map_err(|_| WireError::at(offset, ErrorKind::Overflow))
}

/// The XOR of `bytes`.
pub fn checksum(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0, |a, b| a ^ b)
}

/// Why a board refused a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NackReason {
    /// The checksum did not match.
    Checksum,
    /// The line was not a frame.
    Format,
    /// A pulse lay outside the board's limits for its channel.
    Range,
    /// More channels than the board drives.
    Channels,
}

impl NackReason {
    /// The code on the wire.
    pub const fn code(self) -> u32 {
        match self {
            NackReason::Checksum => 1,
            NackReason::Format => 2,
            NackReason::Range => 3,
            NackReason::Channels => 4,
        }
    }

    /// The reason of a code.
    pub const fn from_code(code: u32) -> Option<Self> {
        match code {
            1 => Some(NackReason::Checksum),
            2 => Some(NackReason::Format),
            3 => Some(NackReason::Range),
            4 => Some(NackReason::Channels),
            _ => None,
        }
    }

    /// The refusal for a frame that did not decode.
    pub const fn of(error: &WireError) -> Self {
        match error.kind {
            ErrorKind::Checksum { .. } => NackReason::Checksum,
            ErrorKind::FieldCount { .. } => NackReason::Channels,
            _ => NackReason::Format,
        }
    }
}

/// A board's answer to a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Reply {
    /// The frame `seq` was applied.
    Ack(u16),
    /// The frame `seq` was refused and nothing moved.
    Nack(u16, NackReason),
}

impl Reply {
    /// Encodes `A<seq>\n` or `N<seq>:<code>\n`; returns the bytes written.
    ///
    /// # Errors
    ///
    /// [`ErrorKind::BufferTooSmall`] when `out` is shorter than 10 bytes.
    pub fn encode(&self, out: &mut [u8]) -> Result<usize, WireError> {
        let mut w = Writer::new(out);
        match *self {
            Reply::Ack(seq) => {
                w.byte(b'A')?;
                w.u32(u32::from(seq))?;
            }
            Reply::Nack(seq, reason) => {
                w.byte(b'N')?;
                w.u32(u32::from(seq))?;
                w.byte(b':')?;
                w.u32(reason.code())?;
            }
        }
        w.byte(b'\n')?;
        Ok(w.len())
    }

    /// Decodes a reply line.
    ///
    /// # Errors
    ///
    /// A [`WireError`] at the byte at fault.
    pub fn decode(line: &[u8]) -> Result<Self, WireError> {
        let (start, body) = trim(line);
        let (&first, rest) = body
            .split_first()
            .ok_or(WireError::at(start, ErrorKind::Empty))?;
        let (seq, n) = leading_u32(rest, start + 1)?
            .ok_or(WireError::at(start + 1, ErrorKind::MissingValue))?;
        let seq = u16::try_from(seq).map_err(|_| WireError::at(start + 1, ErrorKind::Overflow))?;
        let tail = &rest[n..];
        match (first, tail) {
            (b'A', []) => Ok(Reply::Ack(seq)),
            (b'N', [b':', code @ ..]) => {
                let at = start + 2 + n;
                let reason = NackReason::from_code(field_u32(code, at)?)
                    .ok_or(WireError::at(at, ErrorKind::OutOfRange))?;
                Ok(Reply::Nack(seq, reason))
            }
            (b'A' | b'N', [b, ..]) => {
                Err(WireError::at(start + 1 + n, ErrorKind::UnexpectedByte(*b)))
            }
            (b'N', []) => Err(WireError::at(start + 1 + n, ErrorKind::MissingValue)),
            _ => Err(WireError::at(start, ErrorKind::UnknownKey)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_round_trip_with_their_checksum() {
        let mut buf = [0u8; MAX_FRAME_LINE];
        let pulses: [u16; MAX_CHANNELS] = core::array::from_fn(|k| 500 + 100 * k as u16);
        let f = PulseFrame::new(u16::MAX, &pulses).unwrap();
        let n = f.encode(&mut buf).unwrap();
        assert!(n <= MAX_FRAME_LINE);
        assert_eq!(PulseFrame::decode(&buf[..n]), Ok(f));
        assert_eq!(PulseFrame::decode(&buf[..n]).unwrap().seq(), u16::MAX);
        // The longest frame fills MAX_FRAME_LINE exactly: the bound is tight.
        let widest = PulseFrame::new(u16::MAX, &[u16::MAX; MAX_CHANNELS]).unwrap();
        assert_eq!(widest.encode(&mut buf), Ok(MAX_FRAME_LINE));
        assert_eq!(PulseFrame::new(7, &[1500]).unwrap().seq(), 7);
        // The checksum of the documented example, XORed outside this crate.
        let body = b"P17:1500,1500,900";
        assert_eq!(checksum(body), 0x55);
    }

    #[test]
    fn a_flipped_bit_is_caught() {
        let mut buf = [0u8; 32];
        let n = PulseFrame::new(3, &[1500, 1200])
            .unwrap()
            .encode(&mut buf)
            .unwrap();
        for i in 0..n - 4 {
            let mut bad = buf;
            bad[i] ^= 0x04;
            let e = PulseFrame::decode(&bad[..n]).unwrap_err();
            assert!(
                matches!(e.kind, ErrorKind::Checksum { .. }),
                "byte {i}: {e}"
            );
            // Pointing at the checksum's first digit, after the `*`.
            assert_eq!(e.offset, n - 3, "byte {i}");
            assert_eq!(NackReason::of(&e), NackReason::Checksum);
        }
    }

    #[test]
    fn names_what_is_wrong() {
        let line = |payload: &[u8]| {
            let mut v = [0u8; 80];
            v[..payload.len()].copy_from_slice(payload);
            let mut w = Writer::new(&mut v[payload.len()..]);
            w.byte(b'*').unwrap();
            w.hex2(checksum(payload)).unwrap();
            (v, payload.len() + 3)
        };
        let error = |payload: &[u8]| {
            let (v, n) = line(payload);
            PulseFrame::decode(&v[..n]).unwrap_err()
        };
        let decode = |payload: &[u8]| error(payload).kind;
        assert_eq!(decode(b"Q1:1500"), ErrorKind::UnknownKey);
        assert_eq!(decode(b"P1"), ErrorKind::MissingValue);
        assert_eq!(decode(b"P70000:1500"), ErrorKind::Overflow);
        assert_eq!(decode(b"P1:1500,,1500"), ErrorKind::NotANumber);
        assert_eq!(decode(b"P1:"), ErrorKind::NotANumber);
        let many = b"P1:1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1";
        assert_eq!(
            decode(many),
            ErrorKind::FieldCount {
                expected: 16,
                got: 17
            }
        );
        // Each error points at where the line went wrong.
        for (payload, offset) in [
            (&b"P1"[..], 1),
            (b"P70000:1500", 1),
            (b"P1:1500,,1500", 8),
            (b"P12:1500,99999", 9),
            (many, 3),
        ] {
            assert_eq!(
                error(payload).offset,
                offset,
                "{:?}",
                core::str::from_utf8(payload)
            );
        }
        assert_eq!(NackReason::of(&error(many)), NackReason::Channels);
        // A checksum that is not hex, two bytes in.
        let bad_sum = PulseFrame::decode(b"  P1:1500*ZZ\n").unwrap_err();
        assert_eq!(
            (bad_sum.kind, bad_sum.offset),
            (ErrorKind::UnexpectedByte(b'Z'), 10)
        );
        assert_eq!(NackReason::of(&error(b"P1")), NackReason::Format);
        assert_eq!(
            PulseFrame::decode(b"P1:1500").unwrap_err().kind,
            ErrorKind::MissingValue
        );
        assert!(PulseFrame::new(0, &[]).is_err());
    }

    #[test]
    fn limits_are_checked_per_channel() {
        let f = PulseFrame::new(0, &[1500, 2600, 1000]).unwrap();
        assert_eq!(f.first_outside(&[(500, 2500); 3]), Some(1));
        assert_eq!(f.first_outside(&[(500, 2600); 3]), None);
        assert_eq!(f.first_outside(&[(500, 2600); 2]), Some(2));
        // Both ends are inside; one below the lower is not.
        assert_eq!(
            f.first_outside(&[(1500, 2600), (500, 2600), (1000, 1000)]),
            None
        );
        assert_eq!(
            f.first_outside(&[(1501, 2600), (500, 2600), (500, 2600)]),
            Some(0)
        );
    }

    #[test]
    fn replies_round_trip() {
        let mut buf = [0u8; 16];
        for r in [
            Reply::Ack(0),
            Reply::Ack(65535),
            Reply::Nack(9, NackReason::Checksum),
            Reply::Nack(9, NackReason::Format),
            Reply::Nack(9, NackReason::Range),
            Reply::Nack(9, NackReason::Channels),
        ] {
            let n = r.encode(&mut buf).unwrap();
            assert_eq!(Reply::decode(&buf[..n]), Ok(r));
        }
        assert_eq!(
            Reply::decode(b"N3:9").unwrap_err().kind,
            ErrorKind::OutOfRange
        );
        assert_eq!(Reply::decode(b"A3x").unwrap_err().offset, 2);
        assert_eq!(
            Reply::decode(b"X3").unwrap_err().kind,
            ErrorKind::UnknownKey
        );
        assert_eq!(
            Reply::decode(b"A").unwrap_err().kind,
            ErrorKind::MissingValue
        );
        // Kinds and offsets, after two bytes of leading space.
        for (line, kind, offset) in [
            (&b"  A"[..], ErrorKind::MissingValue, 3),
            (b"  A70000", ErrorKind::Overflow, 3),
            (b"  N37:9", ErrorKind::OutOfRange, 6),
            (b"  A37x", ErrorKind::UnexpectedByte(b'x'), 5),
            (b"  N37", ErrorKind::MissingValue, 5),
            (b"  X3", ErrorKind::UnknownKey, 2),
            (b"   N7:9", ErrorKind::OutOfRange, 6),
            (b"  A99999999999", ErrorKind::Overflow, 3),
        ] {
            let e = Reply::decode(line).unwrap_err();
            assert_eq!(
                (e.kind, e.offset),
                (kind, offset),
                "{:?}",
                core::str::from_utf8(line)
            );
        }
    }
}
