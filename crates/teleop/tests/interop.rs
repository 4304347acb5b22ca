//! The messages against a second CDR implementation: the `cdr` crate
//! (serde-based, written apart from ours) reads what phalanx writes and
//! writes what phalanx reads, for `sensor_msgs/JointState` and
//! `diagnostic_msgs/DiagnosticArray` laid out field by field from their
//! ROS 2 definitions; and, over Zenoh, reads the very payload a
//! `TargetPublisher` puts on the wire.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use phalanx_teleop::msg::{DiagnosticArray, DiagnosticStatus, JointState, Level, RosMessage, Time};
use proptest::prelude::*;
use serde::{Deserialize, Serialize};

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct RosTime {
    sec: i32,
    nanosec: u32,
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Header {
    stamp: RosTime,
    frame_id: String,
}

/// `sensor_msgs/msg/JointState`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct RosJointState {
    header: Header,
    name: Vec<String>,
    position: Vec<f64>,
    velocity: Vec<f64>,
    effort: Vec<f64>,
}

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct KeyValue {
    key: String,
    value: String,
}

/// `diagnostic_msgs/msg/DiagnosticStatus` (`level` is a `byte`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct RosStatus {
    level: u8,
    name: String,
    message: String,
    hardware_id: String,
    values: Vec<KeyValue>,
}

/// `diagnostic_msgs/msg/DiagnosticArray`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct RosDiagnosticArray {
    header: Header,
    status: Vec<RosStatus>,
}

fn theirs(bytes: &[u8]) -> RosJointState {
    cdr::deserialize::<RosJointState>(bytes).unwrap()
}

fn encode<T: Serialize>(value: &T) -> Vec<u8> {
    cdr::serialize::<_, _, cdr::CdrLe>(value, cdr::Infinite).unwrap()
}

fn level_byte(level: Level) -> u8 {
    match level {
        Level::Ok => 0,
        Level::Warn => 1,
        Level::Error => 2,
        Level::Stale => 3,
    }
}

fn name() -> impl Strategy<Value = String> {
    // Any text, multi-byte characters included: lengths are bytes.
    "[a-zA-Z0-9_ éß→]{0,12}"
}

fn joint_state() -> impl Strategy<Value = JointState> {
    (
        any::<i32>(),
        0u32..1_000_000_000,
        name(),
        prop::collection::vec(name(), 0..6),
        prop::collection::vec(any::<f64>(), 0..6),
        prop::collection::vec(-1e3f64..1e3, 0..3),
        prop::collection::vec(-1e3f64..1e3, 0..3),
    )
        .prop_map(
            |(sec, nanosec, frame_id, name, position, velocity, effort)| JointState {
                stamp: Time { sec, nanosec },
                frame_id,
                name,
                position,
                velocity,
                effort,
            },
        )
}

/// Bitwise equality of float lists, so that NaN payloads count.
fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

proptest! {
    #[test]
    fn joint_states_cross_between_the_two_implementations(m in joint_state()) {
        let ours = m.to_cdr().unwrap();
        let read = theirs(&ours);
        prop_assert_eq!(read.header.stamp.sec, m.stamp.sec);
        prop_assert_eq!(read.header.stamp.nanosec, m.stamp.nanosec);
        prop_assert_eq!(&read.header.frame_id, &m.frame_id);
        prop_assert_eq!(&read.name, &m.name);
        prop_assert!(same_bits(&read.position, &m.position));
        prop_assert_eq!(&read.velocity, &m.velocity);
        prop_assert_eq!(&read.effort, &m.effort);
        // Theirs written, ours read: the same message, and the same bytes.
        let written = encode(&read);
        let back = JointState::from_cdr(&written).unwrap();
        prop_assert_eq!(&back.name, &m.name);
        prop_assert!(same_bits(&back.position, &m.position));
        prop_assert_eq!(back.stamp, m.stamp);
        prop_assert_eq!(written, ours);
    }

    #[test]
    fn diagnostics_cross_between_the_two_implementations(
        sec in any::<i32>(),
        statuses in prop::collection::vec(
            (0usize..4, name(), name(), prop::collection::vec((name(), name()), 0..4)),
            0..4,
        ),
    ) {
        let levels = [Level::Ok, Level::Warn, Level::Error, Level::Stale];
        let m = DiagnosticArray {
            stamp: Time { sec, nanosec: 5 },
            frame_id: "hand".into(),
            status: statuses
                .iter()
                .map(|(l, n, msg, values)| DiagnosticStatus {
                    level: levels[*l],
                    name: n.clone(),
                    message: msg.clone(),
                    hardware_id: "board".into(),
                    values: values.clone(),
                })
                .collect(),
        };
        let ours = m.to_cdr().unwrap();
        let read = cdr::deserialize::<RosDiagnosticArray>(&ours).unwrap();
        prop_assert_eq!(read.status.len(), m.status.len());
        for (r, s) in read.status.iter().zip(&m.status) {
            prop_assert_eq!(r.level, level_byte(s.level));
            prop_assert_eq!(&r.name, &s.name);
            prop_assert_eq!(&r.message, &s.message);
            prop_assert_eq!(&r.hardware_id, &s.hardware_id);
            let kv: Vec<(String, String)> =
                r.values.iter().map(|k| (k.key.clone(), k.value.clone())).collect();
            prop_assert_eq!(&kv, &s.values);
        }
        prop_assert_eq!(DiagnosticArray::from_cdr(&encode(&read)).unwrap(), m);
    }
}

/// The payload a `TargetPublisher` puts on the wire, taken by a plain
/// Zenoh subscriber and read by the other implementation.
#[cfg(feature = "zenoh")]
#[test]
fn a_published_target_reads_the_same_with_the_other_implementation() {
    use phalanx_teleop::keys::{qualified, topic_key};
    use phalanx_teleop::link::{LinkConfig, TARGETS, TargetPublisher, open};
    use phalanx_teleop::zenoh::Wait;
    use std::time::{Duration, Instant};
    let port = phalanx_testkit::free_port();
    let listener = open(&LinkConfig::listening_on("127.0.0.1", port)).unwrap();
    let key = topic_key::<JointState>(0, &qualified("/phalanx", TARGETS).unwrap()).unwrap();
    let subscriber = listener.declare_subscriber(key).wait().unwrap();
    let operator_config = LinkConfig::connecting_to("127.0.0.1", port);
    let operator_session = open(&operator_config).unwrap();
    let names = vec!["thumb_servo".to_string(), "index_servo".to_string()];
    let mut operator = TargetPublisher::new(&operator_session, &operator_config, names).unwrap();
    let stamp = 1_766_000_000_123_456_789;
    let deadline = Instant::now() + Duration::from_secs(5);
    let mut sample = None;
    while Instant::now() < deadline && sample.is_none() {
        operator.send(&[0.25, -1.5], stamp).unwrap();
        sample = subscriber
            .recv_timeout(Duration::from_millis(20))
            .ok()
            .flatten();
    }
    let sample = sample.expect("no target arrived");
    let read = theirs(&sample.payload().to_bytes());
    assert_eq!(read.name, ["thumb_servo", "index_servo"]);
    assert_eq!(read.position, [0.25, -1.5]);
    assert_eq!(
        (read.header.stamp.sec, read.header.stamp.nanosec),
        (1_766_000_000, 123_456_789)
    );
    assert!(read.velocity.is_empty() && read.effort.is_empty());
}
