//! Glove formats with named channels: which value of a line feeds which
//! channel of a frame.

use crate::error::{Error, Result};
use phalanx_math::Finger;
use phalanx_wire::{AnalogMax, Buttons, Delimited, GloveInput, Info, WireError, alpha, legacy};

/// One value of an OpenGloves line, by the channel name that selects it.
///
/// | name | value |
/// | --- | --- |
/// | `thumb` … `little` | whole-finger curl, counts |
/// | `thumb_splay` … | splay, counts |
/// | `thumb_j0` … `little_j3` | joint curl, counts (the finger's curl when not sent) |
/// | `joy_x`, `joy_y`, `trigger` | joystick axes and analog trigger, counts |
/// | `joy_click`, `trigger_click`, `a`, `b`, `grab`, `pinch`, `menu`, `calibrate` | 1 when pressed, else 0 |
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GloveValue {
    /// A finger's whole curl.
    Curl(Finger),
    /// A finger's splay.
    Splay(Finger),
    /// Joint 0–3 of a finger.
    Joint(Finger, usize),
    /// Joystick x (0) or y (1).
    Joystick(usize),
    /// The analog trigger.
    Trigger,
    /// A button or gesture, 0 or 1.
    Button(Buttons),
}

const BUTTON_NAMES: [(&str, Buttons); 8] = [
    ("joy_click", Buttons::JOYSTICK),
    ("trigger_click", Buttons::TRIGGER),
    ("a", Buttons::A),
    ("b", Buttons::B),
    ("grab", Buttons::GRAB),
    ("pinch", Buttons::PINCH),
    ("menu", Buttons::MENU),
    ("calibrate", Buttons::CALIBRATE),
];

const OPENGLOVES_HINT: &str = "a finger name (thumb, index, middle, ring, little), <finger>_splay, \
     <finger>_j0..j3, joy_x, joy_y, trigger, joy_click, trigger_click, a, b, grab, pinch, menu, calibrate";

impl GloveValue {
    /// The value a channel name selects.
    ///
    /// # Errors
    ///
    /// [`Error::UnknownChannel`] listing the names there are.
    pub fn from_name(name: &str) -> Result<Self> {
        let unknown = || Error::UnknownChannel {
            name: name.to_string(),
            format: "OpenGloves",
            hint: OPENGLOVES_HINT,
        };
        let lower = name.trim().to_ascii_lowercase();
        if let Some(&(_, b)) = BUTTON_NAMES.iter().find(|(n, _)| *n == lower) {
            return Ok(GloveValue::Button(b));
        }
        match lower.as_str() {
            "joy_x" => return Ok(GloveValue::Joystick(0)),
            "joy_y" => return Ok(GloveValue::Joystick(1)),
            "trigger" => return Ok(GloveValue::Trigger),
            _ => {}
        }
        let (finger, part) = lower.split_once('_').unwrap_or((&lower, ""));
        let finger = Finger::from_name(finger).map_err(|_| unknown())?;
        match part {
            "" => Ok(GloveValue::Curl(finger)),
            "splay" => Ok(GloveValue::Splay(finger)),
            "j0" | "j1" | "j2" | "j3" => Ok(GloveValue::Joint(
                finger,
                usize::from(part.as_bytes()[1] - b'0'),
            )),
            _ => Err(unknown()),
        }
    }

    /// The value in `input`, as a float of counts (NaN when not sent).
    fn read(self, input: &GloveInput) -> f64 {
        let counts = |v: Option<u32>| v.map_or(f64::NAN, f64::from);
        match self {
            GloveValue::Curl(f) => counts(input.curl[f as usize]),
            GloveValue::Splay(f) => counts(input.splay[f as usize]),
            GloveValue::Joint(f, j) => counts(input.joint_or_curl(f as usize, j)),
            GloveValue::Joystick(a) => counts(input.joystick[a]),
            GloveValue::Trigger => counts(input.trigger),
            GloveValue::Button(b) => f64::from(u8::from(input.buttons.contains(b))),
        }
    }
}

impl GloveValue {
    /// Puts `v` (counts, or a button's 0/1) into `input`.
    fn write(self, v: f64, input: &mut GloveInput) -> Result<(), WireError> {
        if let GloveValue::Button(b) = self {
            if v != 0.0 && !v.is_nan() {
                input.buttons = input.buttons.with(b);
            }
            return Ok(());
        }
        let counts = if v.is_nan() {
            None
        } else if v.is_finite() && v > -0.5 && v < f64::from(u32::MAX) {
            // Inside u32 after rounding; the encoder checks the maximum.
            Some(v.round() as u32)
        } else {
            return Err(WireError {
                offset: 0,
                kind: phalanx_wire::ErrorKind::OutOfRange,
            });
        };
        let slot = match self {
            GloveValue::Curl(f) => &mut input.curl[f as usize],
            GloveValue::Splay(f) => &mut input.splay[f as usize],
            GloveValue::Joint(f, j) => &mut input.joints[f as usize][j],
            GloveValue::Joystick(a) => &mut input.joystick[a],
            GloveValue::Trigger | GloveValue::Button(_) => &mut input.trigger,
        };
        *slot = counts;
        Ok(())
    }
}

/// What a line was.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LineKind {
    /// A frame of readings, written into the caller's values.
    Frame,
    /// The glove's info packet (OpenGloves).
    Info(Info),
    /// A header of channel names (delimited text), which gloves print once
    /// at start-up.
    Header,
}

/// A glove's line format and the channels it feeds, in order.
#[derive(Debug, Clone, PartialEq)]
pub struct GloveFormat {
    kind: Kind,
    names: Vec<String>,
}

#[derive(Debug, Clone, PartialEq)]
enum Kind {
    Alpha(AnalogMax, Vec<GloveValue>),
    Legacy(AnalogMax, Vec<GloveValue>),
    Delimited(Delimited),
}

/// The most channels a format feeds.
pub const MAX_CHANNELS: usize = 256;

fn named_values(channels: &[&str]) -> Result<(Vec<String>, Vec<GloveValue>)> {
    phalanx_math::check::size("glove channels", &[channels.len()], MAX_CHANNELS)?;
    let values = channels
        .iter()
        .map(|n| GloveValue::from_name(n))
        .collect::<Result<_>>()?;
    Ok((channels.iter().map(|n| n.to_string()).collect(), values))
}

impl GloveFormat {
    /// OpenGloves alpha lines, feeding `channels` (names of
    /// [`GloveValue`]) in counts of `max`.
    ///
    /// # Errors
    ///
    /// [`Error::UnknownChannel`], [`Error::TooLarge`] beyond
    /// [`MAX_CHANNELS`].
    pub fn opengloves(max: AnalogMax, channels: &[&str]) -> Result<Self> {
        let (names, values) = named_values(channels)?;
        Ok(Self {
            kind: Kind::Alpha(max, values),
            names,
        })
    }

    /// OpenGloves legacy lines (curls, joystick and six flags).
    ///
    /// # Errors
    ///
    /// As [`GloveFormat::opengloves`]; splay, joint, trigger, menu and
    /// calibrate channels always read NaN or 0, since the format has none.
    pub fn legacy(max: AnalogMax, channels: &[&str]) -> Result<Self> {
        let (names, values) = named_values(channels)?;
        Ok(Self {
            kind: Kind::Legacy(max, values),
            names,
        })
    }

    /// Delimited text, one reading per channel in the order of `channels`.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] for no channels, [`Error::TooLarge`]
    /// beyond [`MAX_CHANNELS`].
    pub fn delimited(format: Delimited, channels: &[&str]) -> Result<Self> {
        phalanx_math::check::size("glove channels", &[channels.len()], MAX_CHANNELS)?;
        if channels.is_empty() {
            return Err(Error::LengthMismatch {
                what: "glove channels",
                expected: 1,
                got: 0,
            });
        }
        Ok(Self {
            kind: Kind::Delimited(format),
            names: channels.iter().map(|n| n.to_string()).collect(),
        })
    }

    /// One value per channel, or a [`phalanx_wire::ErrorKind::FieldCount`].
    fn check_width(&self, got: usize) -> Result<(), WireError> {
        if got == self.names.len() {
            return Ok(());
        }
        Err(WireError {
            offset: 0,
            kind: phalanx_wire::ErrorKind::FieldCount {
                expected: self.names.len(),
                got,
            },
        })
    }

    /// The channel names, in frame order.
    pub fn channels(&self) -> &[String] {
        &self.names
    }

    /// The largest analog count of the OpenGloves formats; `None` for
    /// delimited text, whose values are whatever the glove sends.
    pub fn analog_max(&self) -> Option<u32> {
        match &self.kind {
            Kind::Alpha(max, _) | Kind::Legacy(max, _) => Some(max.get()),
            Kind::Delimited(_) => None,
        }
    }

    /// The format's name: `opengloves`, `legacy` or `delimited`.
    pub fn name(&self) -> &'static str {
        match self.kind {
            Kind::Alpha(..) => "opengloves",
            Kind::Legacy(..) => "legacy",
            Kind::Delimited(_) => "delimited",
        }
    }

    /// Decodes one line into `values`, one per channel (NaN for a value
    /// the line did not carry). Nothing is allocated.
    ///
    /// ```
    /// use phalanx_io::{GloveFormat, LineKind};
    /// use phalanx_io::wire::AnalogMax;
    ///
    /// let glove = GloveFormat::opengloves(AnalogMax::ESP32, &["thumb", "index"])?;
    /// let mut values = [0.0; 2];
    /// assert_eq!(glove.decode(b"A4095B0\n", &mut values)?, LineKind::Frame);
    /// assert_eq!(values, [4095.0, 0.0]); // counts, as the glove sent them
    /// assert!(glove.decode(b"A40x95\n", &mut values).is_err());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    ///
    /// # Errors
    ///
    /// The [`WireError`] of a malformed line; `values` may then be
    /// partly written. `values` of another length than the channels is
    /// a [`phalanx_wire::ErrorKind::FieldCount`].
    pub fn decode(&self, line: &[u8], values: &mut [f64]) -> Result<LineKind, WireError> {
        self.check_width(values.len())?;
        let read_all = |input: &GloveInput, map: &[GloveValue], values: &mut [f64]| {
            for (v, m) in values.iter_mut().zip(map) {
                *v = m.read(input);
            }
        };
        match &self.kind {
            Kind::Alpha(max, map) => {
                let mut input = GloveInput::default();
                match alpha::decode_into(line, *max, &mut input)? {
                    None => {
                        read_all(&input, map, values);
                        Ok(LineKind::Frame)
                    }
                    Some(info) => Ok(LineKind::Info(info)),
                }
            }
            Kind::Legacy(max, map) => {
                let input = legacy::decode(line, *max)?;
                read_all(&input, map, values);
                Ok(LineKind::Frame)
            }
            Kind::Delimited(format) => match format.decode(line, values) {
                Err(_) if format.header_fields(line) == Some(self.names.len()) => {
                    Ok(LineKind::Header)
                }
                Err(e) => Err(e),
                Ok(()) => Ok(LineKind::Frame),
            },
        }
    }

    /// Encodes a frame of channel values as the glove sends it, ending in
    /// `\n` (the inverse of [`GloveFormat::decode`]); returns the bytes
    /// written. For the OpenGloves formats counts are rounded, a NaN value
    /// is not sent, and a button channel is pressed when non-zero; a
    /// channel that appears twice sends its last value.
    ///
    /// # Errors
    ///
    /// [`phalanx_wire::ErrorKind::FieldCount`] for another number of
    /// values than channels; [`phalanx_wire::ErrorKind::OutOfRange`] for
    /// a count that is negative or infinite, and the errors of the wire
    /// encoders (a count above the analog maximum, a legacy field not
    /// given, `out` too short).
    pub fn encode(&self, values: &[f64], out: &mut [u8]) -> Result<usize, WireError> {
        self.check_width(values.len())?;
        let input = |map: &[GloveValue]| -> Result<GloveInput, WireError> {
            let mut input = GloveInput::default();
            for (&v, m) in values.iter().zip(map) {
                m.write(v, &mut input)?;
            }
            Ok(input)
        };
        match &self.kind {
            Kind::Alpha(max, map) => alpha::encode_input(&input(map)?, *max, out),
            Kind::Legacy(max, map) => legacy::encode(&input(map)?, *max, out),
            Kind::Delimited(format) => format.encode(values, out),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn channel_names_select_values() {
        let f = GloveFormat::opengloves(
            AnalogMax::ESP32,
            &[
                "thumb",
                "index_splay",
                "middle_j2",
                "joy_y",
                "trigger",
                "grab",
                "pinky",
            ],
        )
        .unwrap();
        let mut v = [0.0; 7];
        let kind = f.decode(b"A10(BB)2000C30F1G2P7L\n", &mut v).unwrap();
        assert_eq!(kind, LineKind::Frame);
        assert_eq!(v[..6], [10.0, 2000.0, 30.0, 2.0, 7.0, 1.0]);
        assert!(v[6].is_nan(), "little curl not sent");
        assert!(matches!(
            GloveFormat::opengloves(AnalogMax::ESP32, &["thumb_j4"]),
            Err(Error::UnknownChannel { .. })
        ));
        assert!(GloveFormat::opengloves(AnalogMax::ESP32, &["wrist"]).is_err());
    }

    #[test]
    fn encode_is_the_inverse_of_decode() {
        let names = [
            "thumb",
            "index_splay",
            "middle_j2",
            "joy_x",
            "joy_y",
            "grab",
        ];
        let values = [10.0, 2000.0, 30.0, 2048.0, 7.0, 1.0];
        for f in [
            GloveFormat::opengloves(AnalogMax::ESP32, &names).unwrap(),
            GloveFormat::delimited(Delimited::SEMICOLON, &names).unwrap(),
        ] {
            let mut line = [0u8; 512];
            let n = f.encode(&values, &mut line).unwrap();
            assert_eq!(line[n - 1], b'\n');
            let mut back = [0.0; 6];
            assert_eq!(f.decode(&line[..n], &mut back), Ok(LineKind::Frame));
            assert_eq!(back, values, "{}", f.name());
        }
        let f = GloveFormat::opengloves(AnalogMax::AVR, &["thumb"]).unwrap();
        let mut line = [0u8; 64];
        for bad in [-3.0, f64::INFINITY, 1e308, 2000.0] {
            assert!(f.encode(&[bad], &mut line).is_err(), "{bad}");
        }
        assert!(f.encode(&[1.0, 2.0], &mut line).is_err());
        // Legacy lines carry every field: a curl not given is refused.
        let l = GloveFormat::legacy(AnalogMax::AVR, &["thumb"]).unwrap();
        assert!(l.encode(&[5.0], &mut line).is_err());
    }

    #[test]
    fn info_and_header_lines_are_told_apart_from_frames() {
        let f = GloveFormat::opengloves(AnalogMax::ESP32, &["thumb"]).unwrap();
        let mut v = [0.0];
        assert!(matches!(
            f.decode(b"Z(ZV)3\n", &mut v),
            Ok(LineKind::Info(_))
        ));
        let d = GloveFormat::delimited(Delimited::COMMA, &["a", "b"]).unwrap();
        let mut v = [0.0; 2];
        assert_eq!(d.decode(b"a,b\r\n", &mut v), Ok(LineKind::Header));
        assert_eq!(d.decode(b"0.5,0.25\r\n", &mut v), Ok(LineKind::Frame));
        assert_eq!(v, [0.5, 0.25]);
        assert!(d.decode(b"0.5,x\r\n", &mut v).is_err());
        // Words of another count than the channels are not the header.
        assert!(d.decode(b"hello\n", &mut v).is_err());
        assert!(d.decode(b"0.5,0.25", &mut [0.0; 3]).is_err());
    }

    #[test]
    fn legacy_lines_feed_named_channels() {
        let f = GloveFormat::legacy(AnalogMax::AVR, &["little", "joy_x", "grab", "thumb_splay"])
            .unwrap();
        let mut v = [0.0; 4];
        f.decode(b"0&0&0&0&900&512&0&0&0&0&0&1&0\n", &mut v)
            .unwrap();
        assert_eq!(v[..3], [900.0, 512.0, 1.0]);
        assert!(v[3].is_nan());
    }
}
