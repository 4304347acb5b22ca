//! The OpenGloves alpha encoding: a line of letter keys, each followed by
//! its value in counts, such as `A512(AB)2047B1023C0D0E0J\n`.
//!
//! Glove to host ([`decode`], [`encode_input`], [`encode_info`]):
//!
//! | key | value |
//! | --- | --- |
//! | `A` `B` `C` `D` `E` | curl of thumb, index, middle, ring, little |
//! | `(AB)` … `(EB)` | splay of each finger |
//! | `(AAA)` … `(EAD)` | curl of each finger's joints 0–3 |
//! | `F` `G` | joystick x, y |
//! | `P` | analog trigger |
//! | `H` `I` `J` `K` `L` `M` `N` `O` | flags without a value: joystick click, trigger click, A, B, grab, pinch, menu, calibrate |
//! | `Z` with `(ZV)` `(ZG)` `(ZH)` | info: firmware version, device type, hand |
//!
//! Host to glove ([`Feedback`]): force feedback `A`–`E` (0–1000 per
//! finger), vibration `F` (Hz) `G` (s) `H` (0–1) with two decimals, `Z`
//! (send info), `(ZA)` and `(ZZ)` (start and stop streaming).
//!
//! The keys are those of the OpenGloves driver's alpha encoding. The
//! decoder is stricter than the driver, which skips bytes it does not
//! know: here any byte outside a key or its value, an unknown key, a key
//! given twice, or a value above the analog maximum is an error naming
//! its offset, so a line from a glove with another format or board is
//! noticed instead of read as zeros.

use crate::error::{ErrorKind, WireError};
use crate::glove::{AnalogMax, Buttons, GloveInput, Info, Packet};
use crate::text::{Writer, leading_u32, trim};

/// The longest input line: every key with a 10-digit value, all flags
/// and `\n` (5 × 11 + 5 × 14 + 20 × 15 + 3 × 11 + 8 + 1 bytes).
pub const MAX_INPUT_LINE: usize = 467;

/// The largest force-feedback value, a finger held fully (0 is free).
pub const FORCE_MAX: u16 = 1000;

/// Letters of the flag keys, in the order of [`Buttons::ALL`].
const FLAG_KEYS: [u8; 8] = *b"HIJKLMNO";
const FINGER_KEYS: [u8; 5] = *b"ABCDE";
const JOINT_KEYS: [u8; 4] = *b"ABCD";

// Input keys as slots: one bit each in a `u64`, to find a key given
// twice. 0–4 curls, 5–9 splays, 10–29 joints (4 per finger), 30–31
// joystick, 32 trigger, 33–40 flags, 41 `Z`, 42–44 info values.
const SPLAY: u8 = 5;
const JOINT: u8 = 10;
const JOYSTICK: u8 = 30;
const TRIGGER: u8 = 32;
const FLAG: u8 = 33;
const INFO: u8 = 41;
const FIRMWARE_VERSION: u8 = 42;
const DEVICE_TYPE: u8 = 43;
const HAND: u8 = 44;
/// Slots of reading keys (flags included) and of info keys.
const READINGS: u64 = (1 << INFO) - 1;
const INFOS: u64 = 0xF << INFO;

// Marks of `ONE_BYTE_KEY` for bytes that are no one-byte key.
const OPEN: u8 = 0x80;
const UNKNOWN: u8 = 0x81;
const STRAY: u8 = 0x82;

/// The slot of each byte as a one-byte key, or a mark: `(` opens a
/// longer key, `Q`–`Y` are letters the encoding does not use, anything
/// else is a stray byte. One lookup per key keeps decoding at the speed
/// of a loop that checks nothing (docs/performance.md).
const ONE_BYTE_KEY: [u8; 256] = {
    let mut table = [STRAY; 256];
    let mut b = 0;
    while b < 256 {
        let c = b as u8;
        table[b] = match c {
            b'A'..=b'E' => c - b'A',
            b'F' | b'G' => JOYSTICK + (c - b'F'),
            b'P' => TRIGGER,
            b'H'..=b'O' => FLAG + (c - b'H'),
            b'Z' => INFO,
            b'Q'..=b'Y' => UNKNOWN,
            b'(' => OPEN,
            _ => STRAY,
        };
        b += 1;
    }
    table
};

/// The decimal at `body[*i..]`, advancing `*i` past its digits (0 when
/// there are none); `None` when it exceeds `u32::MAX`.
#[inline(always)]
fn digits_u32(body: &[u8], i: &mut usize) -> Option<u32> {
    // Up to ten digits cannot overflow a u64: check once after them.
    let mut value: u64 = 0;
    let mut n = 0;
    while n < 10 {
        match body.get(*i + n) {
            Some(&b) if b.is_ascii_digit() => value = value * 10 + u64::from(b - b'0'),
            _ => break,
        }
        n += 1;
    }
    *i += n;
    // More digits (leading zeros, or an overflow): one at a time.
    while let Some(&b) = body.get(*i).filter(|b| b.is_ascii_digit()) {
        value = value * 10 + u64::from(b - b'0');
        if value > u64::from(u32::MAX) {
            return None;
        }
        *i += 1;
    }
    u32::try_from(value).ok()
}

/// The slot and length of the key in parentheses at the start of `bytes`
/// (which starts with `(`): the first `)` within five bytes closes it.
fn paren_key(bytes: &[u8]) -> Result<(u8, usize), ErrorKind> {
    // A splay, the common case: `(` finger `B` `)`.
    if let [_, f @ b'A'..=b'E', b'B', b')', ..] = *bytes {
        return Ok((SPLAY + (f - b'A'), 4));
    }
    let close = bytes
        .iter()
        .take(5)
        .position(|&b| b == b')')
        .ok_or(ErrorKind::UnclosedKey)?;
    let slot = match bytes[1..close] {
        [f @ b'A'..=b'E', b'B'] => SPLAY + (f - b'A'),
        [f @ b'A'..=b'E', b'A', j @ b'A'..=b'D'] => JOINT + 4 * (f - b'A') + (j - b'A'),
        [b'Z', b'V'] => FIRMWARE_VERSION,
        [b'Z', b'G'] => DEVICE_TYPE,
        [b'Z', b'H'] => HAND,
        _ => return Err(ErrorKind::UnknownKey),
    };
    Ok((slot, close + 1))
}

/// Decodes one line from a glove. Trailing `\r`, `\n` and surrounding
/// spaces are ignored; nothing is allocated.
///
/// ```
/// use phalanx_wire::{alpha, AnalogMax, Buttons, Packet};
/// let Packet::Input(input) = alpha::decode(b"A4095(AB)2048B0C1024D0E0J\n", AnalogMax::ESP32)? else {
///     panic!("not an input line");
/// };
/// assert_eq!(input.curl[0], Some(4095));
/// assert_eq!(input.splay[0], Some(2048));
/// assert!(input.buttons.contains(Buttons::A));
/// // The same line read as if from a 10-bit board: the first value is too large.
/// let err = alpha::decode(b"A4095B0", AnalogMax::AVR).unwrap_err();
/// assert_eq!(err.offset, 1);
/// # Ok::<(), phalanx_wire::WireError>(())
/// ```
///
/// # Errors
///
/// A [`WireError`] with the offset of the first byte at fault: an empty
/// line, an unexpected byte, an unknown or repeated key, a missing value
/// (or a value after a flag), a value above `max`, or an info key in a
/// line of readings.
pub fn decode(line: &[u8], max: AnalogMax) -> Result<Packet, WireError> {
    let mut input = GloveInput::default();
    Ok(match decode_into(line, max, &mut input)? {
        Some(info) => Packet::Info(info),
        None => Packet::Input(input),
    })
}

/// [`decode`] into a frame the caller keeps from line to line, so that a
/// stream is read without copying frames: `input` is cleared, then
/// filled; an info packet is returned as `Some` (and leaves `input`
/// cleared).
///
/// ```
/// use phalanx_wire::{alpha, AnalogMax, GloveInput};
/// let mut input = GloveInput::default();
/// for line in [&b"A10B20\n"[..], b"A30\n"] {
///     assert_eq!(alpha::decode_into(line, AnalogMax::AVR, &mut input)?, None);
/// }
/// assert_eq!((input.curl[0], input.curl[1]), (Some(30), None));
/// # Ok::<(), phalanx_wire::WireError>(())
/// ```
///
/// # Errors
///
/// As [`decode`]; `input` then holds what came before the error.
pub fn decode_into(
    line: &[u8],
    max: AnalogMax,
    input: &mut GloveInput,
) -> Result<Option<Info>, WireError> {
    *input = GloveInput::default();
    let (start, body) = trim(line);
    if body.is_empty() {
        return Err(WireError::at(start, ErrorKind::Empty));
    }
    let mut info = Info::default();
    let mut seen = 0u64;
    let mut i = 0;
    while let Some(&first) = body.get(i) {
        let key_at = start + i;
        let (slot, len) = match ONE_BYTE_KEY[usize::from(first)] {
            OPEN => paren_key(&body[i..]).map_err(|kind| WireError::at(key_at, kind))?,
            UNKNOWN => return Err(WireError::at(key_at, ErrorKind::UnknownKey)),
            STRAY => return Err(WireError::at(key_at, ErrorKind::UnexpectedByte(first))),
            slot => (slot, 1),
        };
        let bit = 1u64 << slot;
        if seen & bit != 0 {
            return Err(WireError::at(key_at, ErrorKind::DuplicateKey));
        }
        seen |= bit;
        if seen & READINGS != 0 && seen & INFOS != 0 {
            return Err(WireError::at(key_at, ErrorKind::MixedPacket));
        }
        i += len;
        let value_at = start + i;
        let digits = i;
        let value = digits_u32(body, &mut i).ok_or(WireError::at(value_at, ErrorKind::Overflow))?;
        let has_value = i > digits;
        if (FLAG..=INFO).contains(&slot) {
            if has_value {
                return Err(WireError::at(
                    value_at,
                    ErrorKind::UnexpectedByte(body[digits]),
                ));
            }
            if slot < INFO {
                input.buttons = input.buttons.with(Buttons::ALL[usize::from(slot - FLAG)]);
            }
            continue;
        }
        if !has_value {
            return Err(WireError::at(value_at, ErrorKind::MissingValue));
        }
        if slot < FLAG {
            max.check(value, value_at)?;
        }
        let s = usize::from(slot);
        match slot {
            0..SPLAY => input.curl[s] = Some(value),
            SPLAY..JOINT => input.splay[s - 5] = Some(value),
            JOINT..JOYSTICK => input.joints[(s - 10) / 4][(s - 10) % 4] = Some(value),
            JOYSTICK..TRIGGER => input.joystick[s - 30] = Some(value),
            TRIGGER => input.trigger = Some(value),
            FIRMWARE_VERSION => info.firmware_version = Some(value),
            DEVICE_TYPE => info.device_type = Some(value),
            _ => info.hand = Some(value),
        }
    }
    Ok((seen & INFOS != 0).then_some(info))
}

/// Encodes a frame of readings as a glove sends it, ending in `\n`: per
/// finger its curl, splay and joints, then joystick, trigger and flags.
/// Returns the number of bytes written.
///
/// # Errors
///
/// [`ErrorKind::AboveMaximum`] for a reading above `max`,
/// [`ErrorKind::BufferTooSmall`] when `out` cannot hold the line (at most
/// [`MAX_INPUT_LINE`] bytes).
pub fn encode_input(
    input: &GloveInput,
    max: AnalogMax,
    out: &mut [u8],
) -> Result<usize, WireError> {
    let mut w = Writer::new(out);
    let reading = |w: &mut Writer<'_>, key: &[u8], value: Option<u32>| match value {
        Some(v) => {
            max.check(v, 0)?;
            w.bytes(key)?;
            w.u32(v)
        }
        None => Ok(()),
    };
    for (f, &letter) in FINGER_KEYS.iter().enumerate() {
        reading(&mut w, &[letter], input.curl[f])?;
        reading(&mut w, &[b'(', letter, b'B', b')'], input.splay[f])?;
        for (j, &joint) in JOINT_KEYS.iter().enumerate() {
            reading(
                &mut w,
                &[b'(', letter, b'A', joint, b')'],
                input.joints[f][j],
            )?;
        }
    }
    reading(&mut w, b"F", input.joystick[0])?;
    reading(&mut w, b"G", input.joystick[1])?;
    reading(&mut w, b"P", input.trigger)?;
    for (b, &letter) in Buttons::ALL.iter().zip(FLAG_KEYS.iter()) {
        if input.buttons.contains(*b) {
            w.byte(letter)?;
        }
    }
    w.byte(b'\n')?;
    Ok(w.len())
}

/// Encodes an info packet, `Z(ZV)…(ZG)…(ZH)…\n`, leaving out fields that
/// are `None`. Returns the number of bytes written.
///
/// # Errors
///
/// [`ErrorKind::BufferTooSmall`] when `out` cannot hold the line.
pub fn encode_info(info: &Info, out: &mut [u8]) -> Result<usize, WireError> {
    let mut w = Writer::new(out);
    w.byte(b'Z')?;
    for (key, value) in [
        (b"(ZV)", info.firmware_version),
        (b"(ZG)", info.device_type),
        (b"(ZH)", info.hand),
    ] {
        if let Some(v) = value {
            w.bytes(key)?;
            w.u32(v)?;
        }
    }
    w.byte(b'\n')?;
    Ok(w.len())
}

/// A line from the host to the glove.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Feedback {
    /// Force feedback per finger, thumb to little: 0 (free) to
    /// [`FORCE_MAX`] (held), `A…B…C…D…E…`.
    Force([u16; 5]),
    /// A vibration, `F…G…H…` with two decimals each.
    Vibration {
        /// Frequency, hertz (0 to 1 000 000).
        frequency_hz: f32,
        /// Duration, seconds (0 to 1 000 000).
        duration_s: f32,
        /// Amplitude, 0 to 1.
        amplitude: f32,
    },
    /// Ask the glove for its info packet (`Z`).
    GetInfo,
    /// Ask the glove to start streaming (`(ZA)`).
    StartStreaming,
    /// Ask the glove to stop streaming (`(ZZ)`).
    StopStreaming,
}

/// The largest frequency or duration a vibration line carries.
const VIBRATION_MAX: f32 = 1.0e6;

impl Feedback {
    /// Encodes the line, ending in `\n`; returns the bytes written.
    ///
    /// ```
    /// use phalanx_wire::alpha::Feedback;
    /// let mut buf = [0u8; 64];
    /// let n = Feedback::Force([0, 250, 500, 750, 1000]).encode(&mut buf)?;
    /// assert_eq!(&buf[..n], b"A0B250C500D750E1000\n");
    /// # Ok::<(), phalanx_wire::WireError>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`ErrorKind::OutOfRange`] for a force above [`FORCE_MAX`] or a
    /// vibration value that is not finite or outside its range;
    /// [`ErrorKind::BufferTooSmall`] when `out` cannot hold the line.
    pub fn encode(&self, out: &mut [u8]) -> Result<usize, WireError> {
        let mut w = Writer::new(out);
        match *self {
            Feedback::Force(forces) => {
                for (&letter, &force) in FINGER_KEYS.iter().zip(forces.iter()) {
                    if force > FORCE_MAX {
                        return Err(WireError::at(0, ErrorKind::OutOfRange));
                    }
                    w.byte(letter)?;
                    w.u32(u32::from(force))?;
                }
            }
            Feedback::Vibration {
                frequency_hz,
                duration_s,
                amplitude,
            } => {
                for (letter, value, top) in [
                    (b'F', frequency_hz, VIBRATION_MAX),
                    (b'G', duration_s, VIBRATION_MAX),
                    (b'H', amplitude, 1.0),
                ] {
                    if !(0.0..=top).contains(&value) {
                        return Err(WireError::at(0, ErrorKind::OutOfRange));
                    }
                    w.byte(letter)?;
                    write_hundredths(&mut w, value)?;
                }
            }
            Feedback::GetInfo => w.byte(b'Z')?,
            Feedback::StartStreaming => w.bytes(b"(ZA)")?,
            Feedback::StopStreaming => w.bytes(b"(ZZ)")?,
        }
        w.byte(b'\n')?;
        Ok(w.len())
    }

    /// Decodes a line from the host, as glove firmware reads it.
    ///
    /// # Errors
    ///
    /// A [`WireError`] at the first byte at fault: a force line needs all
    /// five fingers, each at most [`FORCE_MAX`]; a vibration line needs
    /// `F`, `G` and `H` in that order, each a decimal inside its range.
    pub fn decode(line: &[u8]) -> Result<Feedback, WireError> {
        let (start, body) = trim(line);
        match body {
            [] => Err(WireError::at(start, ErrorKind::Empty)),
            b"Z" => Ok(Feedback::GetInfo),
            b"(ZA)" => Ok(Feedback::StartStreaming),
            b"(ZZ)" => Ok(Feedback::StopStreaming),
            [b'F', ..] => decode_vibration(body, start),
            _ => decode_force(body, start),
        }
    }
}

fn decode_force(body: &[u8], start: usize) -> Result<Feedback, WireError> {
    let mut forces = [0u16; 5];
    let mut i = 0;
    for (f, &letter) in FINGER_KEYS.iter().enumerate() {
        match body.get(i) {
            Some(&b) if b == letter => i += 1,
            Some(&b) => return Err(WireError::at(start + i, ErrorKind::UnexpectedByte(b))),
            None => return Err(WireError::at(start + i, ErrorKind::MissingValue)),
        }
        let (v, n) = leading_u32(&body[i..], start + i)?
            .ok_or(WireError::at(start + i, ErrorKind::MissingValue))?;
        if v > u32::from(FORCE_MAX) {
            return Err(WireError::at(start + i, ErrorKind::OutOfRange));
        }
        forces[f] = v as u16;
        i += n;
    }
    match body.get(i) {
        None => Ok(Feedback::Force(forces)),
        Some(&b) => Err(WireError::at(start + i, ErrorKind::UnexpectedByte(b))),
    }
}

fn decode_vibration(body: &[u8], start: usize) -> Result<Feedback, WireError> {
    let mut values = [0f32; 3];
    let mut i = 0;
    for (k, (&letter, top)) in b"FGH"
        .iter()
        .zip([VIBRATION_MAX, VIBRATION_MAX, 1.0])
        .enumerate()
    {
        match body.get(i) {
            Some(&b) if b == letter => i += 1,
            Some(&b) => return Err(WireError::at(start + i, ErrorKind::UnexpectedByte(b))),
            None => return Err(WireError::at(start + i, ErrorKind::MissingValue)),
        }
        let len = body[i..]
            .iter()
            .take_while(|b| b.is_ascii_digit() || **b == b'.')
            .count();
        let text = core::str::from_utf8(&body[i..i + len])
            .map_err(|_| WireError::at(start + i, ErrorKind::NotANumber))?;
        let v: f32 = text
            .parse()
            .map_err(|_| WireError::at(start + i, ErrorKind::NotANumber))?;
        if !(0.0..=top).contains(&v) {
            return Err(WireError::at(start + i, ErrorKind::OutOfRange));
        }
        values[k] = v;
        i += len;
    }
    match body.get(i) {
        None => Ok(Feedback::Vibration {
            frequency_hz: values[0],
            duration_s: values[1],
            amplitude: values[2],
        }),
        Some(&b) => Err(WireError::at(start + i, ErrorKind::UnexpectedByte(b))),
    }
}

/// `value` (checked to be in 0..=1e6) with two decimals, rounded half up.
fn write_hundredths(w: &mut Writer<'_>, value: f32) -> Result<(), WireError> {
    // 1e8 hundredths fit in u32; f64 keeps the rounding of f32 values exact.
    let hundredths = (f64::from(value) * 100.0 + 0.5) as u32;
    w.u32(hundredths / 100)?;
    w.byte(b'.')?;
    let frac = hundredths % 100;
    w.byte(b'0' + (frac / 10) as u8)?;
    w.byte(b'0' + (frac % 10) as u8)
}

#[cfg(test)]
#[path = "alpha_reference.rs"]
mod reference;

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The digits at the start of `bytes` read one at a time.
    fn plain_digits(bytes: &[u8]) -> (Option<u32>, usize) {
        let n = bytes.iter().take_while(|b| b.is_ascii_digit()).count();
        let mut v: u64 = 0;
        for &b in &bytes[..n] {
            v = v * 10 + u64::from(b - b'0');
            if v > u64::from(u32::MAX) {
                return (None, 0);
            }
        }
        (u32::try_from(v).ok(), n)
    }

    proptest! {
        // Lines of the encoding's own bytes, so that most reach deep into
        // the decoder: the same packet, or the same error at the same byte.
        #[test]
        fn decodes_as_the_reference_decoder(
            line in prop::collection::vec(prop::sample::select(&b"ABCDEFGHIJKLMNOPQZ()0123456789 \r\n\xff"[..]), 0..40),
            avr in any::<bool>(),
        ) {
            let max = if avr { AnalogMax::AVR } else { AnalogMax::ESP32 };
            prop_assert_eq!(decode(&line, max), reference::decode(&line, max), "{:?}", String::from_utf8_lossy(&line));
        }

        // Any bytes, and digit runs of every length with any byte after.
        #[test]
        fn ten_at_a_time_reads_digits_as_one_at_a_time(
            bytes in prop::collection::vec(any::<u8>(), 0..24),
            digits in "[0-9]{0,12}",
            after in any::<u8>(),
        ) {
            let mut run = digits.into_bytes();
            run.push(after);
            for case in [&bytes[..], &run[..]] {
                let mut i = 0;
                let got = digits_u32(case, &mut i);
                let (want, n) = plain_digits(case);
                prop_assert_eq!(got, want, "{:?}", case);
                if want.is_some() {
                    prop_assert_eq!(i, n, "{:?}", case);
                }
            }
        }
    }

    fn input(line: &[u8], max: AnalogMax) -> GloveInput {
        match decode(line, max) {
            Ok(Packet::Input(i)) => i,
            other => panic!("{other:?}"),
        }
    }

    fn kind(line: &[u8]) -> (usize, ErrorKind) {
        let e = decode(line, AnalogMax::ESP32).unwrap_err();
        (e.offset, e.kind)
    }

    #[test]
    fn reads_a_lucidgloves_line_with_every_kind_of_key() {
        let i = input(
            b"A100(AB)2000(AAA)11(AAD)14B200(BB)2100C300D400E500(EAC)55F2047G10P3000HJM\r\n",
            AnalogMax::ESP32,
        );
        assert_eq!(
            i.curl,
            [Some(100), Some(200), Some(300), Some(400), Some(500)]
        );
        assert_eq!(i.splay[..2], [Some(2000), Some(2100)]);
        assert_eq!(i.splay[2], None);
        assert_eq!(i.joints[0], [Some(11), None, None, Some(14)]);
        assert_eq!(i.joints[4][2], Some(55));
        assert_eq!(i.joystick, [Some(2047), Some(10)]);
        assert_eq!(i.trigger, Some(3000));
        let pressed = Buttons::JOYSTICK.with(Buttons::A).with(Buttons::PINCH);
        assert_eq!(i.buttons, pressed);
        // Joints fall back to the whole-finger curl, as in the driver.
        assert_eq!(i.joint_or_curl(0, 1), Some(100));
        assert_eq!(i.joint_or_curl(0, 3), Some(14));
        assert_eq!(i.joint_or_curl(5, 0), None);
    }

    #[test]
    fn fractions_and_centred_axes_follow_the_analog_maximum() {
        let max = AnalogMax::AVR;
        assert_eq!(max.fraction(1023), 1.0);
        assert_eq!(max.centred(0), -1.0);
        assert!((AnalogMax::ESP32.centred(2048) - 1.0 / 4095.0).abs() < 1e-12);
        assert!(AnalogMax::new(0).is_err());
    }

    #[test]
    fn reads_an_info_packet() {
        let p = decode(b"Z(ZV)3(ZG)0(ZH)1\n", AnalogMax::ESP32).unwrap();
        let info = Info {
            firmware_version: Some(3),
            device_type: Some(0),
            hand: Some(1),
        };
        assert_eq!(p, Packet::Info(info));
        let mut buf = [0u8; 32];
        let n = encode_info(&info, &mut buf).unwrap();
        assert_eq!(&buf[..n], b"Z(ZV)3(ZG)0(ZH)1\n");
    }

    #[test]
    fn names_the_offset_and_cause_of_each_fault() {
        assert_eq!(kind(b"  \r\n"), (4, ErrorKind::Empty));
        assert_eq!(kind(b"A10 B20"), (3, ErrorKind::UnexpectedByte(b' ')));
        assert_eq!(kind(b"A10Q5"), (3, ErrorKind::UnknownKey));
        assert_eq!(kind(b"A10(AC)5"), (3, ErrorKind::UnknownKey));
        assert_eq!(kind(b"A10(AB5"), (3, ErrorKind::UnclosedKey));
        assert_eq!(kind(b"A10B5A3"), (5, ErrorKind::DuplicateKey));
        assert_eq!(kind(b"A10B"), (4, ErrorKind::MissingValue));
        assert_eq!(kind(b"AJ"), (1, ErrorKind::MissingValue));
        assert_eq!(kind(b"J1"), (1, ErrorKind::UnexpectedByte(b'1')));
        assert_eq!(kind(b"A99999999999"), (1, ErrorKind::Overflow));
        assert_eq!(kind(b"A1(ZV)2"), (2, ErrorKind::MixedPacket));
        assert_eq!(kind(b"\xffA1"), (0, ErrorKind::UnexpectedByte(0xff)));
        assert_eq!(
            decode(b"A1B1024", AnalogMax::AVR).unwrap_err(),
            WireError::at(
                3,
                ErrorKind::AboveMaximum {
                    value: 1024,
                    max: 1023
                }
            )
        );
    }

    #[test]
    fn encodes_what_it_decodes() {
        let line = b"A100(AB)2000(AAA)11B200C300D400E500F2047G10P3000HJM\n";
        let i = input(line, AnalogMax::ESP32);
        let mut buf = [0u8; MAX_INPUT_LINE];
        let n = encode_input(&i, AnalogMax::ESP32, &mut buf).unwrap();
        assert_eq!(&buf[..n], &line[..]);
        assert_eq!(
            encode_input(&i, AnalogMax::AVR, &mut buf).unwrap_err().kind,
            ErrorKind::AboveMaximum {
                value: 2000,
                max: 1023
            }
        );
        assert_eq!(
            encode_input(&i, AnalogMax::ESP32, &mut buf[..10])
                .unwrap_err()
                .kind,
            ErrorKind::BufferTooSmall
        );
    }

    #[test]
    fn the_longest_input_line_fits_max_input_line() {
        let all = Some(u32::MAX);
        let i = GloveInput {
            curl: [all; 5],
            splay: [all; 5],
            joints: [[all; 4]; 5],
            joystick: [all; 2],
            trigger: all,
            buttons: Buttons::ALL.iter().fold(Buttons::NONE, |b, &x| b.with(x)),
        };
        let max = AnalogMax::new(u32::MAX).unwrap();
        let mut buf = [0u8; MAX_INPUT_LINE];
        let n = encode_input(&i, max, &mut buf).unwrap();
        assert_eq!(n, MAX_INPUT_LINE);
        assert_eq!(decode(&buf[..n], max), Ok(Packet::Input(i)));
    }

    #[test]
    fn feedback_lines_round_trip() {
        let mut buf = [0u8; 64];
        for fb in [
            Feedback::Force([0, 1, 500, 999, 1000]),
            Feedback::Vibration {
                frequency_hz: 180.0,
                duration_s: 0.25,
                amplitude: 0.5,
            },
            Feedback::GetInfo,
            Feedback::StartStreaming,
            Feedback::StopStreaming,
        ] {
            let n = fb.encode(&mut buf).unwrap();
            assert_eq!(Feedback::decode(&buf[..n]), Ok(fb), "{:?}", &buf[..n]);
        }
        // 2.125 is exact in f32 and rounds half up.
        let n = Feedback::Vibration {
            frequency_hz: 2.125,
            duration_s: 2.0,
            amplitude: 1.0,
        }
        .encode(&mut buf)
        .unwrap();
        assert_eq!(&buf[..n], b"F2.13G2.00H1.00\n");
    }

    #[test]
    fn feedback_refuses_values_outside_their_ranges() {
        let mut buf = [0u8; 64];
        let out = |fb: Feedback| fb.encode(&mut [0u8; 64]).unwrap_err().kind;
        assert_eq!(
            out(Feedback::Force([1001, 0, 0, 0, 0])),
            ErrorKind::OutOfRange
        );
        for bad in [f32::NAN, -1.0, f32::INFINITY, 2.0e6] {
            let v = Feedback::Vibration {
                frequency_hz: bad,
                duration_s: 0.0,
                amplitude: 0.0,
            };
            assert_eq!(out(v), ErrorKind::OutOfRange);
        }
        assert_eq!(Feedback::decode(b"A0B0C0D0E1001").unwrap_err().offset, 9);
        assert_eq!(
            Feedback::decode(b"A0B0C0D0").unwrap_err().kind,
            ErrorKind::MissingValue
        );
        assert_eq!(
            Feedback::decode(b"F1G1H2").unwrap_err().kind,
            ErrorKind::OutOfRange
        );
        assert_eq!(Feedback::decode(b"F1G.H1").unwrap_err().offset, 3);
        let n = Feedback::GetInfo.encode(&mut buf).unwrap();
        assert_eq!(&buf[..n], b"Z\n");
    }
}
