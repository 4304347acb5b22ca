//! The alpha decoder as first written, key by key through an enum: the
//! reference that the table-driven decoder is checked against, byte for
//! byte, error for error (tests only).

use crate::error::{ErrorKind, WireError};
use crate::glove::{AnalogMax, Buttons, GloveInput, Info, Packet};
use crate::text::{leading_u32, trim};

const FINGER_KEYS: [u8; 5] = *b"ABCDE";
const JOINT_KEYS: [u8; 4] = *b"ABCD";

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Key {
    Curl(usize),
    Splay(usize),
    Joint(usize, usize),
    Joystick(usize),
    Trigger,
    Flag(usize),
    Info,
    FirmwareVersion,
    DeviceType,
    Hand,
}

impl Key {
    /// A distinct bit per key, to find keys given twice.
    fn bit(self) -> u64 {
        let n = match self {
            Key::Curl(f) => f,
            Key::Splay(f) => 5 + f,
            Key::Joint(f, j) => 10 + 4 * f + j,
            Key::Joystick(a) => 30 + a,
            Key::Trigger => 32,
            Key::Flag(b) => 33 + b,
            Key::Info => 41,
            Key::FirmwareVersion => 42,
            Key::DeviceType => 43,
            Key::Hand => 44,
        };
        1 << n
    }

    fn takes_value(self) -> bool {
        !matches!(self, Key::Flag(_) | Key::Info)
    }

    fn is_info(self) -> bool {
        matches!(
            self,
            Key::Info | Key::FirmwareVersion | Key::DeviceType | Key::Hand
        )
    }
}

fn position(keys: &[u8], b: u8) -> Option<usize> {
    keys.iter().position(|&k| k == b)
}

/// The key at the start of `bytes` (non-empty) and its length in bytes.
fn input_key(bytes: &[u8], offset: usize) -> Result<(Key, usize), WireError> {
    let first = bytes[0];
    if first == b'(' {
        let close = bytes
            .iter()
            .take(5)
            .position(|&b| b == b')')
            .ok_or(WireError::at(offset, ErrorKind::UnclosedKey))?;
        let inner = &bytes[1..close];
        let key = match *inner {
            [f, b'B'] => position(&FINGER_KEYS, f).map(Key::Splay),
            [f, b'A', j] => position(&FINGER_KEYS, f)
                .zip(position(&JOINT_KEYS, j))
                .map(|(f, j)| Key::Joint(f, j)),
            [b'Z', b'V'] => Some(Key::FirmwareVersion),
            [b'Z', b'G'] => Some(Key::DeviceType),
            [b'Z', b'H'] => Some(Key::Hand),
            _ => None,
        };
        return key
            .map(|k| (k, close + 1))
            .ok_or(WireError::at(offset, ErrorKind::UnknownKey));
    }
    let key = match first {
        b'A'..=b'E' => Key::Curl(usize::from(first - b'A')),
        b'F' | b'G' => Key::Joystick(usize::from(first - b'F')),
        b'P' => Key::Trigger,
        b'H'..=b'O' => Key::Flag(usize::from(first - b'H')),
        b'Z' => Key::Info,
        b'Q'..=b'Y' => return Err(WireError::at(offset, ErrorKind::UnknownKey)),
        other => return Err(WireError::at(offset, ErrorKind::UnexpectedByte(other))),
    };
    Ok((key, 1))
}

pub(super) fn decode(line: &[u8], max: AnalogMax) -> Result<Packet, WireError> {
    let (start, body) = trim(line);
    if body.is_empty() {
        return Err(WireError::at(start, ErrorKind::Empty));
    }
    let mut input = GloveInput::default();
    let mut info = Info::default();
    let (mut seen, mut readings, mut infos) = (0u64, false, false);
    let mut i = 0;
    while i < body.len() {
        let key_at = start + i;
        let (key, len) = input_key(&body[i..], key_at)?;
        if seen & key.bit() != 0 {
            return Err(WireError::at(key_at, ErrorKind::DuplicateKey));
        }
        seen |= key.bit();
        if key.is_info() {
            infos = true;
        } else {
            readings = true;
        }
        if readings && infos {
            return Err(WireError::at(key_at, ErrorKind::MixedPacket));
        }
        i += len;
        let value_at = start + i;
        let value = match (key.takes_value(), leading_u32(&body[i..], value_at)?) {
            (true, Some((v, n))) => {
                i += n;
                v
            }
            (true, None) => return Err(WireError::at(value_at, ErrorKind::MissingValue)),
            (false, None) => 0,
            (false, Some(_)) => {
                return Err(WireError::at(value_at, ErrorKind::UnexpectedByte(body[i])));
            }
        };
        let reading = || max.check(value, value_at).map(Some);
        match key {
            Key::Curl(f) => input.curl[f] = reading()?,
            Key::Splay(f) => input.splay[f] = reading()?,
            Key::Joint(f, j) => input.joints[f][j] = reading()?,
            Key::Joystick(a) => input.joystick[a] = reading()?,
            Key::Trigger => input.trigger = reading()?,
            Key::Flag(b) => input.buttons = input.buttons.with(Buttons::ALL[b]),
            Key::Info => {}
            Key::FirmwareVersion => info.firmware_version = Some(value),
            Key::DeviceType => info.device_type = Some(value),
            Key::Hand => info.hand = Some(value),
        }
    }
    Ok(if infos {
        Packet::Info(info)
    } else {
        Packet::Input(input)
    })
}
