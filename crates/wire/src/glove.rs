//! What a glove sends: per-finger curls, splays and joint values in
//! analog counts, a joystick, a trigger and buttons, or an info packet.
//!
//! Fingers are indexed thumb first (0 thumb, 1 index, 2 middle, 3 ring,
//! 4 little), the order of the OpenGloves keys `A` to `E`.

use crate::error::{ErrorKind, WireError};

/// The largest count a glove's ADC sends: the value of a fully bent
/// finger. Boards differ, and a wrong maximum halves or quadruples every
/// reading, so it is a setting, never assumed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct AnalogMax(u32);

impl AnalogMax {
    /// 10-bit ADCs: Arduino Uno, Nano, Mega (AVR).
    pub const AVR: AnalogMax = AnalogMax(1023);
    /// 12-bit ADCs: ESP32, the LucidGloves boards and the OpenGloves
    /// driver's default.
    pub const ESP32: AnalogMax = AnalogMax(4095);

    /// A maximum of `max` counts.
    ///
    /// # Errors
    ///
    /// [`ErrorKind::OutOfRange`] for 0, which would divide by zero.
    pub const fn new(max: u32) -> Result<Self, WireError> {
        if max == 0 {
            Err(WireError::at(0, ErrorKind::OutOfRange))
        } else {
            Ok(AnalogMax(max))
        }
    }

    /// The maximum, in counts.
    pub const fn get(self) -> u32 {
        self.0
    }

    /// `value / max`, in [0, 1] for a value the decoder accepted.
    pub fn fraction(self, value: u32) -> f64 {
        f64::from(value) / f64::from(self.0)
    }

    /// `2 · value / max − 1`, in [−1, 1]: a splay or joystick axis
    /// centred on half the range, as the OpenGloves driver reads them.
    pub fn centred(self, value: u32) -> f64 {
        2.0 * self.fraction(value) - 1.0
    }

    pub(crate) fn check(self, value: u32, offset: usize) -> Result<u32, WireError> {
        if value > self.0 {
            Err(WireError::at(
                offset,
                ErrorKind::AboveMaximum { value, max: self.0 },
            ))
        } else {
            Ok(value)
        }
    }
}

/// A set of pressed buttons and active gestures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Buttons(u8);

impl Buttons {
    /// The joystick pressed in (`H`).
    pub const JOYSTICK: Buttons = Buttons(1);
    /// The trigger button (`I`).
    pub const TRIGGER: Buttons = Buttons(1 << 1);
    /// Button A (`J`).
    pub const A: Buttons = Buttons(1 << 2);
    /// Button B (`K`).
    pub const B: Buttons = Buttons(1 << 3);
    /// The grab gesture (`L`).
    pub const GRAB: Buttons = Buttons(1 << 4);
    /// The pinch gesture (`M`).
    pub const PINCH: Buttons = Buttons(1 << 5);
    /// The system menu button (`N`).
    pub const MENU: Buttons = Buttons(1 << 6);
    /// The glove's calibration button (`O`).
    pub const CALIBRATE: Buttons = Buttons(1 << 7);

    /// Every button, in the order of their keys `H` to `O`.
    pub const ALL: [Buttons; 8] = [
        Buttons::JOYSTICK,
        Buttons::TRIGGER,
        Buttons::A,
        Buttons::B,
        Buttons::GRAB,
        Buttons::PINCH,
        Buttons::MENU,
        Buttons::CALIBRATE,
    ];

    /// No button pressed.
    pub const NONE: Buttons = Buttons(0);

    /// Whether every button of `other` is pressed here.
    pub const fn contains(self, other: Buttons) -> bool {
        self.0 & other.0 == other.0
    }

    /// These buttons and those of `other`.
    #[must_use]
    pub const fn with(self, other: Buttons) -> Buttons {
        Buttons(self.0 | other.0)
    }

    /// Whether no button is pressed.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }
}

/// One frame of glove input, in analog counts (`None`: not sent).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct GloveInput {
    /// Whole-finger curl, thumb to little (`A` to `E`).
    pub curl: [Option<u32>; 5],
    /// Splay, thumb to little (`(AB)` to `(EB)`); half the range is
    /// straight.
    pub splay: [Option<u32>; 5],
    /// Per-joint curl, four joints per finger from the knuckle out
    /// (`(AAA)` to `(EAD)`).
    pub joints: [[Option<u32>; 4]; 5],
    /// Joystick x and y (`F`, `G`); half the range is centred.
    pub joystick: [Option<u32>; 2],
    /// The analog trigger (`P`).
    pub trigger: Option<u32>,
    /// Buttons pressed and gestures active (`H` to `O`).
    pub buttons: Buttons,
}

impl GloveInput {
    /// The curl of `joint` of `finger`, falling back to the finger's whole
    /// curl when the joint was not sent, as the OpenGloves driver does.
    /// `None` for an index out of range or when neither was sent.
    pub fn joint_or_curl(&self, finger: usize, joint: usize) -> Option<u32> {
        let own = self.joints.get(finger)?.get(joint)?;
        own.or(self.curl[finger])
    }
}

/// The glove's description of itself (an OpenGloves `Z` packet).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Info {
    /// Firmware version (`(ZV)`).
    pub firmware_version: Option<u32>,
    /// Device type (`(ZG)`; 0 is LucidGloves).
    pub device_type: Option<u32>,
    /// Hand (`(ZH)`; 0 left, 1 right).
    pub hand: Option<u32>,
}

/// A decoded line from a glove.
// Without an allocator a packet cannot box its frame; it lives on the
// stack for one line.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Packet {
    /// A frame of readings.
    Input(GloveInput),
    /// The glove's info.
    Info(Info),
}
