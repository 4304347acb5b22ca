//! The OpenGloves legacy encoding: thirteen integers separated by `&`,
//! `thumb&index&middle&ring&little&joyX&joyY&joyClick&trigger&A&B&grab&pinch\n`,
//! the last six flags 0 or 1; force feedback back to the glove as five
//! integers, `thumb&index&middle&ring&little\n`.

use crate::alpha::FORCE_MAX;
use crate::error::{ErrorKind, WireError};
use crate::glove::{AnalogMax, Buttons, GloveInput};
use crate::text::{Writer, field_u32, trim};

/// Fields of a legacy input line.
pub const FIELDS: usize = 13;

/// The flags of fields 7 to 12, in order: the first six buttons of
/// the alpha encoding.
const FLAGS: &[Buttons] = Buttons::ALL.split_at(6).0;

/// Splits `body` at `&` into `fields`, with each field's offset; returns
/// how many fields the line has (which may exceed `fields.len()`).
fn split<'a>(body: &'a [u8], start: usize, fields: &mut [(usize, &'a [u8])]) -> usize {
    let mut count = 0;
    let mut at = 0;
    for part in body.split(|&b| b == b'&') {
        if let Some(slot) = fields.get_mut(count) {
            *slot = (start + at, part);
        }
        count += 1;
        at += part.len() + 1;
    }
    count
}

/// Decodes a legacy input line into curls, joystick and flags (the
/// format has no splay, joints, trigger value, menu or calibrate).
///
/// ```
/// use phalanx_wire::{legacy, AnalogMax, Buttons};
/// let i = legacy::decode(b"0&256&512&768&1023&512&512&0&1&0&0&1&0\n", AnalogMax::AVR)?;
/// assert_eq!(i.curl[4], Some(1023));
/// assert!(i.buttons.contains(Buttons::TRIGGER) && i.buttons.contains(Buttons::GRAB));
/// # Ok::<(), phalanx_wire::WireError>(())
/// ```
///
/// # Errors
///
/// A [`WireError`] at the field at fault: not thirteen fields, a field
/// that is not an unsigned integer, a reading above `max`, a flag that is
/// neither 0 nor 1.
pub fn decode(line: &[u8], max: AnalogMax) -> Result<GloveInput, WireError> {
    let (start, body) = trim(line);
    if body.is_empty() {
        return Err(WireError::at(start, ErrorKind::Empty));
    }
    let mut fields = [(0, &[][..]); FIELDS];
    let got = split(body, start, &mut fields);
    if got != FIELDS {
        return Err(WireError::at(
            start,
            ErrorKind::FieldCount {
                expected: FIELDS,
                got,
            },
        ));
    }
    let mut values = [0u32; FIELDS];
    for (v, &(at, field)) in values.iter_mut().zip(fields.iter()) {
        *v = field_u32(field, at)?;
    }
    let mut input = GloveInput::default();
    for f in 0..5 {
        input.curl[f] = Some(max.check(values[f], fields[f].0)?);
    }
    for a in 0..2 {
        input.joystick[a] = Some(max.check(values[5 + a], fields[5 + a].0)?);
    }
    for (k, flag) in FLAGS.iter().enumerate() {
        match values[7 + k] {
            0 => {}
            1 => input.buttons = input.buttons.with(*flag),
            _ => return Err(WireError::at(fields[7 + k].0, ErrorKind::NotAFlag)),
        }
    }
    Ok(input)
}

/// Encodes the curls, joystick and the six legacy flags of `input`,
/// ending in `\n`; returns the bytes written.
///
/// # Errors
///
/// [`ErrorKind::MissingValue`] when a curl or joystick axis is `None`
/// (every legacy field is required), [`ErrorKind::AboveMaximum`] for a
/// reading above `max`, [`ErrorKind::BufferTooSmall`] when `out` is
/// shorter than the line (at most 140 bytes).
pub fn encode(input: &GloveInput, max: AnalogMax, out: &mut [u8]) -> Result<usize, WireError> {
    let mut w = Writer::new(out);
    let readings = input.curl.iter().chain(input.joystick.iter());
    for (k, value) in readings.enumerate() {
        let v = value.ok_or(WireError::at(0, ErrorKind::MissingValue))?;
        if k > 0 {
            w.byte(b'&')?;
        }
        w.u32(max.check(v, 0)?)?;
    }
    for &flag in FLAGS {
        w.byte(b'&')?;
        w.byte(if input.buttons.contains(flag) {
            b'1'
        } else {
            b'0'
        })?;
    }
    w.byte(b'\n')?;
    Ok(w.len())
}

/// Encodes force feedback, five values `0..=FORCE_MAX` thumb first.
///
/// # Errors
///
/// [`ErrorKind::OutOfRange`] for a value above
/// [`FORCE_MAX`], [`ErrorKind::BufferTooSmall`]
/// when `out` is shorter than the line.
pub fn encode_force(forces: &[u16; 5], out: &mut [u8]) -> Result<usize, WireError> {
    let mut w = Writer::new(out);
    for (k, &f) in forces.iter().enumerate() {
        if f > FORCE_MAX {
            return Err(WireError::at(0, ErrorKind::OutOfRange));
        }
        if k > 0 {
            w.byte(b'&')?;
        }
        w.u32(u32::from(f))?;
    }
    w.byte(b'\n')?;
    Ok(w.len())
}

/// Decodes a legacy force-feedback line, as glove firmware reads it.
///
/// # Errors
///
/// A [`WireError`] at the field at fault: not five fields, not an
/// integer, above [`FORCE_MAX`].
pub fn decode_force(line: &[u8]) -> Result<[u16; 5], WireError> {
    let (start, body) = trim(line);
    let mut fields = [(0, &[][..]); 5];
    let got = split(body, start, &mut fields);
    if got != 5 {
        return Err(WireError::at(
            start,
            ErrorKind::FieldCount { expected: 5, got },
        ));
    }
    let mut forces = [0u16; 5];
    for (f, &(at, field)) in forces.iter_mut().zip(fields.iter()) {
        let v = field_u32(field, at)?;
        if v > u32::from(FORCE_MAX) {
            return Err(WireError::at(at, ErrorKind::OutOfRange));
        }
        *f = v as u16;
    }
    Ok(forces)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_a_frame() {
        let line = b"0&256&512&768&1023&512&0&1&0&1&0&0&1\n";
        let i = decode(line, AnalogMax::AVR).unwrap();
        assert_eq!(i.joystick, [Some(512), Some(0)]);
        assert_eq!(
            i.buttons,
            Buttons::JOYSTICK.with(Buttons::A).with(Buttons::PINCH)
        );
        let mut buf = [0u8; 140];
        let n = encode(&i, AnalogMax::AVR, &mut buf).unwrap();
        assert_eq!(&buf[..n], &line[..]);
    }

    #[test]
    fn names_the_field_at_fault() {
        let err = |line: &[u8]| decode(line, AnalogMax::AVR).unwrap_err();
        assert_eq!(
            err(b"1&2&3").kind,
            ErrorKind::FieldCount {
                expected: 13,
                got: 3
            }
        );
        assert_eq!(
            err(b"0&0&0&0&0&0&0&0&0&0&0&0&0&0").kind,
            ErrorKind::FieldCount {
                expected: 13,
                got: 14
            }
        );
        let e = err(b"0&0&x&0&0&0&0&0&0&0&0&0&0");
        assert_eq!((e.offset, e.kind), (4, ErrorKind::NotANumber));
        let e = err(b"0&0&0&0&4095&0&0&0&0&0&0&0&0");
        assert_eq!(e.offset, 8);
        assert!(matches!(
            e.kind,
            ErrorKind::AboveMaximum {
                value: 4095,
                max: 1023
            }
        ));
        let e = err(b"0&0&0&0&0&0&0&0&0&2&0&0&0");
        assert_eq!((e.offset, e.kind), (18, ErrorKind::NotAFlag));
        assert_eq!(err(b"0&0&0&0&0&0&0&0&0&&0&0&0").kind, ErrorKind::NotANumber);
        assert_eq!(err(b"\n").kind, ErrorKind::Empty);
    }

    #[test]
    fn encoding_needs_every_field() {
        let i = GloveInput::default();
        assert_eq!(
            encode(&i, AnalogMax::AVR, &mut [0u8; 140])
                .unwrap_err()
                .kind,
            ErrorKind::MissingValue
        );
    }

    #[test]
    fn force_lines_round_trip_and_refuse_excess() {
        let mut buf = [0u8; 32];
        let n = encode_force(&[0, 10, 500, 999, 1000], &mut buf).unwrap();
        assert_eq!(&buf[..n], b"0&10&500&999&1000\n");
        assert_eq!(decode_force(&buf[..n]), Ok([0, 10, 500, 999, 1000]));
        assert_eq!(decode_force(b"0&0&0&0&1001").unwrap_err().offset, 8);
        assert!(encode_force(&[1001, 0, 0, 0, 0], &mut buf).is_err());
    }
}
