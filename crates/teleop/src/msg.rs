//! The ROS 2 messages teleoperation sends, with their CDR encoding and
//! type descriptions: `sensor_msgs/msg/JointState` for joint targets and
//! the hand's state (radians), `diagnostic_msgs/msg/DiagnosticArray` for
//! faults and link quality. Both are standard types, so `ros2 topic echo`
//! reads them without a package of ours.

use crate::cdr::{Reader, Writer};
use crate::error::Result;
use crate::typehash::{Field, FieldType, TypeDescription, type_hash};

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds since the epoch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Time {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds, `0..1e9`.
    pub nanosec: u32,
}

impl Time {
    /// From nanoseconds since the epoch; saturates at the ends of the
    /// `int32` seconds (the year 2038 and 1901).
    pub fn from_nanos(ns: i64) -> Self {
        let (sec, nanosec) = (ns.div_euclid(1_000_000_000), ns.rem_euclid(1_000_000_000));
        match i32::try_from(sec) {
            Ok(sec) => Self {
                sec,
                nanosec: nanosec as u32,
            },
            Err(_) if sec > 0 => Self {
                sec: i32::MAX,
                nanosec: 999_999_999,
            },
            Err(_) => Self {
                sec: i32::MIN,
                nanosec: 0,
            },
        }
    }

    /// Nanoseconds since the epoch.
    pub fn as_nanos(&self) -> i64 {
        i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
    }

    /// Whether `nanosec` is below one second, as ROS 2 requires.
    fn check(&self) -> Result<()> {
        if self.nanosec < 1_000_000_000 {
            Ok(())
        } else {
            Err(crate::Error::InvalidParameter {
                name: "stamp nanosec",
                value: f64::from(self.nanosec),
                reason: "must lie in 0..1e9",
            })
        }
    }

    fn write(&self, w: &mut Writer) -> Result<()> {
        self.check()?;
        w.i32(self.sec);
        w.u32(self.nanosec);
        Ok(())
    }

    fn read(r: &mut Reader<'_>) -> Result<Self> {
        let time = Self {
            sec: r.i32()?,
            nanosec: r.u32()?,
        };
        time.check()?;
        Ok(time)
    }
}

const TIME: TypeDescription = TypeDescription {
    name: "builtin_interfaces/msg/Time",
    fields: &[
        Field {
            name: "sec",
            ty: FieldType::Int32,
        },
        Field {
            name: "nanosec",
            ty: FieldType::Uint32,
        },
    ],
};

const HEADER: TypeDescription = TypeDescription {
    name: "std_msgs/msg/Header",
    fields: &[
        Field {
            name: "stamp",
            ty: FieldType::Nested("builtin_interfaces/msg/Time"),
        },
        Field {
            name: "frame_id",
            ty: FieldType::String,
        },
    ],
};

/// A ROS 2 message type: its description and encoding.
pub trait RosMessage: Sized {
    /// The type and every type it nests.
    fn description() -> (TypeDescription, Vec<TypeDescription>);

    /// Its CDR bytes.
    ///
    /// # Errors
    ///
    /// [`crate::Error::BadName`] for text holding a NUL; [`crate::Error::TooLarge`]
    /// for a sequence past `u32::MAX` elements;
    /// [`crate::Error::InvalidParameter`] for a stamp whose `nanosec` is
    /// not below one second.
    fn to_cdr(&self) -> Result<Vec<u8>>;

    /// From CDR bytes.
    ///
    /// # Errors
    ///
    /// [`crate::Error::Malformed`] for bytes that are not such a message,
    /// [`crate::Error::InvalidParameter`] for a stamp whose `nanosec` is
    /// not below one second.
    fn from_cdr(bytes: &[u8]) -> Result<Self>;

    /// The REP-2016 type hash, `RIHS01_…`.
    fn type_hash() -> String {
        let (top, refs) = Self::description();
        type_hash(&top, &refs.iter().collect::<Vec<_>>())
    }

    /// The type's DDS name, as key expressions carry it.
    fn dds_name() -> String {
        Self::description().0.dds_name()
    }
}

/// `sensor_msgs/msg/JointState`: named joints with positions (rad or m),
/// velocities and efforts; any of the three lists may be empty.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointState {
    /// The header's stamp.
    pub stamp: Time,
    /// The header's frame.
    pub frame_id: String,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions, rad (revolute) or m (prismatic).
    pub position: Vec<f64>,
    /// Velocities, rad/s or m/s.
    pub velocity: Vec<f64>,
    /// Efforts, N·m or N.
    pub effort: Vec<f64>,
}

impl RosMessage for JointState {
    fn description() -> (TypeDescription, Vec<TypeDescription>) {
        const F64S: FieldType = FieldType::Sequence(&FieldType::Float64);
        const TOP: TypeDescription = TypeDescription {
            name: "sensor_msgs/msg/JointState",
            fields: &[
                Field {
                    name: "header",
                    ty: FieldType::Nested("std_msgs/msg/Header"),
                },
                Field {
                    name: "name",
                    ty: FieldType::Sequence(&FieldType::String),
                },
                Field {
                    name: "position",
                    ty: F64S,
                },
                Field {
                    name: "velocity",
                    ty: F64S,
                },
                Field {
                    name: "effort",
                    ty: F64S,
                },
            ],
        };
        (TOP, vec![HEADER, TIME])
    }

    fn to_cdr(&self) -> Result<Vec<u8>> {
        let mut w = Writer::new();
        self.stamp.write(&mut w)?;
        w.string(&self.frame_id)?;
        w.strings(&self.name)?;
        w.f64s(&self.position)?;
        w.f64s(&self.velocity)?;
        w.f64s(&self.effort)?;
        Ok(w.finish())
    }

    fn from_cdr(bytes: &[u8]) -> Result<Self> {
        let mut r = Reader::new(bytes, "JointState")?;
        let msg = Self {
            stamp: Time::read(&mut r)?,
            frame_id: r.string()?,
            name: r.strings()?,
            position: r.f64s()?,
            velocity: r.f64s()?,
            effort: r.f64s()?,
        };
        r.finish()?;
        Ok(msg)
    }
}

/// The level of a [`DiagnosticStatus`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Level {
    /// All well.
    #[default]
    Ok,
    /// Working, with a warning.
    Warn,
    /// Not working.
    Error,
    /// No recent data.
    Stale,
}

impl Level {
    fn byte(self) -> u8 {
        match self {
            Self::Ok => 0,
            Self::Warn => 1,
            Self::Error => 2,
            Self::Stale => 3,
        }
    }

    fn from_byte(b: u8) -> Option<Self> {
        Some(match b {
            0 => Self::Ok,
            1 => Self::Warn,
            2 => Self::Error,
            3 => Self::Stale,
            _ => return None,
        })
    }
}

/// `diagnostic_msgs/msg/DiagnosticStatus`: one component's state.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DiagnosticStatus {
    /// How it is.
    pub level: Level,
    /// The component.
    pub name: String,
    /// What is the matter, in words.
    pub message: String,
    /// Which piece of hardware.
    pub hardware_id: String,
    /// Readings, as text.
    pub values: Vec<(String, String)>,
}

/// `diagnostic_msgs/msg/DiagnosticArray`: the states of several
/// components at one time.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DiagnosticArray {
    /// The header's stamp.
    pub stamp: Time,
    /// The header's frame.
    pub frame_id: String,
    /// One per component.
    pub status: Vec<DiagnosticStatus>,
}

const KEY_VALUE: TypeDescription = TypeDescription {
    name: "diagnostic_msgs/msg/KeyValue",
    fields: &[
        Field {
            name: "key",
            ty: FieldType::String,
        },
        Field {
            name: "value",
            ty: FieldType::String,
        },
    ],
};

const DIAGNOSTIC_STATUS: TypeDescription = TypeDescription {
    name: "diagnostic_msgs/msg/DiagnosticStatus",
    fields: &[
        Field {
            name: "level",
            ty: FieldType::Byte,
        },
        Field {
            name: "name",
            ty: FieldType::String,
        },
        Field {
            name: "message",
            ty: FieldType::String,
        },
        Field {
            name: "hardware_id",
            ty: FieldType::String,
        },
        Field {
            name: "values",
            ty: FieldType::Sequence(&FieldType::Nested("diagnostic_msgs/msg/KeyValue")),
        },
    ],
};

impl RosMessage for DiagnosticArray {
    fn description() -> (TypeDescription, Vec<TypeDescription>) {
        const TOP: TypeDescription = TypeDescription {
            name: "diagnostic_msgs/msg/DiagnosticArray",
            fields: &[
                Field {
                    name: "header",
                    ty: FieldType::Nested("std_msgs/msg/Header"),
                },
                Field {
                    name: "status",
                    ty: FieldType::Sequence(&FieldType::Nested(
                        "diagnostic_msgs/msg/DiagnosticStatus",
                    )),
                },
            ],
        };
        (TOP, vec![HEADER, TIME, DIAGNOSTIC_STATUS, KEY_VALUE])
    }

    fn to_cdr(&self) -> Result<Vec<u8>> {
        let mut w = Writer::new();
        self.stamp.write(&mut w)?;
        w.string(&self.frame_id)?;
        w.count("DiagnosticArray status", self.status.len())?;
        for s in &self.status {
            w.u8(s.level.byte());
            w.string(&s.name)?;
            w.string(&s.message)?;
            w.string(&s.hardware_id)?;
            w.count("DiagnosticStatus values", s.values.len())?;
            for (k, v) in &s.values {
                w.string(k)?;
                w.string(v)?;
            }
        }
        Ok(w.finish())
    }

    fn from_cdr(bytes: &[u8]) -> Result<Self> {
        let mut r = Reader::new(bytes, "DiagnosticArray")?;
        let stamp = Time::read(&mut r)?;
        let frame_id = r.string()?;
        // A status is at least a level and three strings.
        let n = r.count(16)?;
        let mut status = Vec::with_capacity(n);
        for _ in 0..n {
            let level = Level::from_byte(r.u8()?)
                .ok_or_else(|| r.malformed("a level other than OK, WARN, ERROR and STALE"))?;
            let (name, message, hardware_id) = (r.string()?, r.string()?, r.string()?);
            let m = r.count(10)?;
            let mut values = Vec::with_capacity(m);
            for _ in 0..m {
                values.push((r.string()?, r.string()?));
            }
            status.push(DiagnosticStatus {
                level,
                name,
                message,
                hardware_id,
                values,
            });
        }
        r.finish()?;
        Ok(Self {
            stamp,
            frame_id,
            status,
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The CDR of a JointState with two joints, laid out by hand from the
    /// message definition (not by the encoder under test).
    #[test]
    fn joint_state_bytes_by_hand() {
        let msg = JointState {
            stamp: Time {
                sec: 1,
                nanosec: 500,
            },
            frame_id: "hand".into(),
            name: vec!["j1".into(), "j2".into()],
            position: vec![0.5, -1.0],
            velocity: vec![],
            effort: vec![],
        };
        let mut want: Vec<u8> = vec![0x00, 0x01, 0x00, 0x00];
        want.extend_from_slice(&1i32.to_le_bytes()); // 0: sec
        want.extend_from_slice(&500u32.to_le_bytes()); // 4: nanosec
        want.extend_from_slice(&5u32.to_le_bytes()); // 8: "hand\0"
        want.extend_from_slice(b"hand\0");
        want.extend_from_slice(&[0, 0, 0]); // 17 → 20
        want.extend_from_slice(&2u32.to_le_bytes()); // 20: two names
        want.extend_from_slice(&3u32.to_le_bytes()); // 24: "j1\0"
        want.extend_from_slice(b"j1\0");
        want.push(0); // 31 → 32
        want.extend_from_slice(&3u32.to_le_bytes()); // 32: "j2\0"
        want.extend_from_slice(b"j2\0");
        want.push(0); // 39 → 40
        want.extend_from_slice(&2u32.to_le_bytes()); // 40: two positions
        want.extend_from_slice(&[0; 4]); // 44 → 48, doubles align to 8
        want.extend_from_slice(&0.5f64.to_le_bytes()); // 48
        want.extend_from_slice(&(-1.0f64).to_le_bytes()); // 56
        want.extend_from_slice(&0u32.to_le_bytes()); // 64: no velocities
        want.extend_from_slice(&0u32.to_le_bytes()); // 68: no efforts
        assert_eq!(msg.to_cdr().unwrap(), want);
        assert_eq!(JointState::from_cdr(&want).unwrap(), msg);
    }

    #[test]
    fn diagnostic_array_bytes_by_hand() {
        let msg = DiagnosticArray {
            stamp: Time { sec: 2, nanosec: 0 },
            frame_id: String::new(),
            status: vec![DiagnosticStatus {
                level: Level::Warn,
                name: "link".into(),
                message: "late".into(),
                hardware_id: String::new(),
                values: vec![("k".into(), "v".into())],
            }],
        };
        let mut want: Vec<u8> = vec![0x00, 0x01, 0x00, 0x00];
        want.extend_from_slice(&2i32.to_le_bytes()); // 0
        want.extend_from_slice(&0u32.to_le_bytes()); // 4
        want.extend_from_slice(&1u32.to_le_bytes()); // 8: ""
        want.push(0); // 12
        want.extend_from_slice(&[0, 0, 0]); // 13 → 16
        want.extend_from_slice(&1u32.to_le_bytes()); // 16: one status
        want.push(1); // 20: WARN
        want.extend_from_slice(&[0, 0, 0]); // 21 → 24
        want.extend_from_slice(&5u32.to_le_bytes()); // 24: "link\0"
        want.extend_from_slice(b"link\0");
        want.extend_from_slice(&[0, 0, 0]); // 33 → 36
        want.extend_from_slice(&5u32.to_le_bytes()); // 36: "late\0"
        want.extend_from_slice(b"late\0");
        want.extend_from_slice(&[0, 0, 0]); // 45 → 48
        want.extend_from_slice(&1u32.to_le_bytes()); // 48: ""
        want.push(0);
        want.extend_from_slice(&[0, 0, 0]); // 53 → 56
        want.extend_from_slice(&1u32.to_le_bytes()); // 56: one value
        want.extend_from_slice(&2u32.to_le_bytes()); // 60: "k\0"
        want.extend_from_slice(b"k\0");
        want.extend_from_slice(&[0, 0]); // 66 → 68
        want.extend_from_slice(&2u32.to_le_bytes()); // 68: "v\0"
        want.extend_from_slice(b"v\0");
        assert_eq!(msg.to_cdr().unwrap(), want);
        assert_eq!(DiagnosticArray::from_cdr(&want).unwrap(), msg);
        let mut bad = want.clone();
        bad[24] = 9; // level 9
        assert!(DiagnosticArray::from_cdr(&bad).is_err());
        assert_eq!(
            DiagnosticArray::dds_name(),
            "diagnostic_msgs::msg::dds_::DiagnosticArray_"
        );
        assert!(DiagnosticArray::type_hash().starts_with("RIHS01_"));
    }

    #[test]
    fn time_from_and_to_nanoseconds() {
        assert_eq!(
            Time::from_nanos(1_500_000_000),
            Time {
                sec: 1,
                nanosec: 500_000_000
            }
        );
        assert_eq!(
            Time::from_nanos(-1),
            Time {
                sec: -1,
                nanosec: 999_999_999
            }
        );
        assert_eq!(Time::from_nanos(i64::MAX).sec, i32::MAX);
        assert_eq!(Time::from_nanos(i64::MIN).sec, i32::MIN);
        assert_eq!(
            Time::from_nanos(123_456_789_012).as_nanos(),
            123_456_789_012
        );
    }

    #[test]
    fn stamps_of_a_second_or_more_of_nanoseconds_are_refused_both_ways() {
        let msg = JointState {
            stamp: Time {
                sec: 3,
                nanosec: 1_000_000_000,
            },
            ..JointState::default()
        };
        assert!(matches!(
            msg.to_cdr(),
            Err(crate::Error::InvalidParameter { value, .. }) if value == 1e9
        ));
        // The same bytes from another publisher: the stamp is the first
        // field after the 4-byte encapsulation header.
        let ok = JointState {
            stamp: Time { sec: 3, nanosec: 0 },
            ..JointState::default()
        };
        let mut bytes = ok.to_cdr().unwrap();
        bytes[8..12].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(JointState::from_cdr(&bytes).is_err());
        bytes[8..12].copy_from_slice(&999_999_999u32.to_le_bytes());
        assert_eq!(
            JointState::from_cdr(&bytes).unwrap().stamp.nanosec,
            999_999_999
        );
    }

    proptest! {
        #[test]
        fn joint_states_round_trip(
            names in proptest::collection::vec("[a-z0-9_]{1,10}", 0..12),
            position in proptest::collection::vec(-10.0..10.0f64, 0..12),
            sec in proptest::num::i32::ANY,
            nanosec in 0u32..1_000_000_000,
        ) {
            let msg = JointState {
                stamp: Time { sec, nanosec },
                frame_id: "base".into(),
                name: names,
                velocity: position.iter().map(|p| p * 2.0).collect(),
                position,
                effort: vec![],
            };
            prop_assert_eq!(JointState::from_cdr(&msg.to_cdr().unwrap()).unwrap(), msg);
        }

        #[test]
        fn cut_joint_states_are_refused(cut in 0usize..70) {
            let msg = JointState {
                name: vec!["a".into(), "b".into()],
                position: vec![1.0, 2.0],
                ..JointState::default()
            };
            let bytes = msg.to_cdr().unwrap();
            let cut = cut.min(bytes.len() - 1);
            prop_assert!(JointState::from_cdr(&bytes[..cut]).is_err());
        }
    }
}
