//! Where ROS 2 looks for a topic on Zenoh: the key expressions, liveliness
//! tokens and sample attachments of rmw_zenoh (its `docs/design.md`,
//! "Topic and Service name mapping" and "Graph Cache"), so that a ROS 2
//! machine running `rmw_zenoh_cpp` sees phalanx's topics as its own:
//!
//! - data: `<domain>/<topic without its leading slash>/<DDS type>/<hash>`;
//! - a node: `@ros2_lv/<domain>/<session>/<node id>/<node id>/NN/<enclave>/<namespace>/<node>`;
//! - a publisher or subscription: the node's fields with the entity's id,
//!   `MP` or `MS`, then `<topic>/<DDS type>/<hash>/<QoS>`, names mangled
//!   (`/` → `%`);
//! - each sample's attachment: sequence number and source time (both
//!   `i64` little endian, ns), then the publisher's 16-byte id after its
//!   length byte.

use crate::error::{Error, Result};
use crate::msg::RosMessage;

/// What a liveliness token announces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EntityKind {
    /// A message publisher, `MP`.
    Publisher,
    /// A message subscription, `MS`.
    Subscription,
}

impl EntityKind {
    fn tag(self) -> &'static str {
        match self {
            Self::Publisher => "MP",
            Self::Subscription => "MS",
        }
    }
}

/// Delivery of a topic, as rmw_zenoh spells it in liveliness tokens.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Retry until delivered (true), or best effort.
    pub reliable: bool,
    /// Keep the last `depth` samples for late subscribers.
    pub transient_local: bool,
    /// Samples kept (keep-last history).
    pub depth: u32,
}

impl Default for Qos {
    /// ROS 2's default profile: reliable, volatile, keep last 10.
    fn default() -> Self {
        Self {
            reliable: true,
            transient_local: false,
            depth: 10,
        }
    }
}

/// rmw_zenoh's own default depth: a field equal to it is left empty.
const RMW_ZENOH_DEFAULT_DEPTH: u32 = 42;

impl Qos {
    /// A profile for a 1 kHz command stream: best effort (a late target is
    /// worthless; the next one is 1 ms away), keep the last one.
    pub fn commands() -> Self {
        Self {
            reliable: false,
            transient_local: false,
            depth: 1,
        }
    }

    /// The compact form of liveliness tokens:
    /// `<reliability>:<durability>:<history>,<depth>:<deadline>:<lifespan>:<liveliness>`,
    /// each policy by its `rmw_qos_*_policy_e` number and left empty when
    /// it equals rmw_zenoh's default (reliable, volatile, keep last 42,
    /// no deadline or lifespan, automatic liveliness).
    pub fn to_keyexpr(&self) -> String {
        let reliability = if self.reliable { "" } else { "2" };
        let durability = if self.transient_local { "1" } else { "" };
        let depth = if self.depth == RMW_ZENOH_DEFAULT_DEPTH {
            String::new()
        } else {
            self.depth.to_string()
        };
        format!("{reliability}:{durability}:,{depth}:,:,:,,")
    }
}

/// The longest fully qualified topic name or namespace ROS 2 takes:
/// 255 characters, less 8 kept for the middleware's prefixes (rmw's
/// `RMW_TOPIC_MAX_NAME_LENGTH`).
pub const MAX_TOPIC_LENGTH: usize = 255 - 8;

/// The longest node name ROS 2 takes (rmw's
/// `RMW_NODE_NAME_MAX_NAME_LENGTH`).
pub const MAX_NODE_NAME_LENGTH: usize = 255;

/// Checks a ROS 2 name (a topic, a namespace or a node name): ASCII
/// letters, digits, `_` and `/` between tokens, no token starting with a
/// digit, no `//`, no trailing `/`, no longer than ROS 2 takes; nothing a
/// key expression would read as a wildcard.
fn check_name(what: &'static str, name: &str, slashes: bool) -> Result<()> {
    let refuse = |reason| {
        Err(Error::BadName {
            what,
            // A name of megabytes is not quoted back whole.
            name: name.chars().take(64).collect(),
            reason,
        })
    };
    let max = if slashes {
        MAX_TOPIC_LENGTH
    } else {
        MAX_NODE_NAME_LENGTH
    };
    if name.len() > max {
        return refuse(if slashes {
            "is longer than the 247 characters ROS 2 takes"
        } else {
            "is longer than the 255 characters ROS 2 takes"
        });
    }
    let body = name.strip_prefix('/').unwrap_or(name);
    if body.is_empty() {
        return refuse("is empty");
    }
    if !slashes && body.contains('/') {
        return refuse("holds a '/'");
    }
    for token in body.split('/') {
        if token.is_empty() {
            return refuse("has an empty token ('//' or a trailing '/')");
        }
        if token.starts_with(|c: char| c.is_ascii_digit()) {
            return refuse("has a token starting with a digit");
        }
        if !token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return refuse("may hold only ASCII letters, digits, '_' and '/'");
        }
    }
    Ok(())
}

/// A topic's fully qualified name: `topic` if absolute, else under
/// `namespace` (`""` or `/` for none).
///
/// # Errors
///
/// [`Error::BadName`] for a name ROS 2 would refuse.
pub fn qualified(namespace: &str, topic: &str) -> Result<String> {
    check_name("topic", topic, true)?;
    if topic.starts_with('/') {
        return Ok(topic.to_string());
    }
    let ns = namespace.trim_end_matches('/');
    if !ns.is_empty() {
        check_name("namespace", ns, true)?;
    }
    let ns = ns.strip_prefix('/').unwrap_or(ns);
    let full = if ns.is_empty() {
        format!("/{topic}")
    } else {
        format!("/{ns}/{topic}")
    };
    // Each part may be short enough and the whole not.
    check_name("topic", &full, true)?;
    Ok(full)
}

/// The data key expression of `topic` (fully qualified) carrying `M` in
/// ROS domain `domain`.
///
/// # Errors
///
/// [`Error::BadName`] for a topic name ROS 2 would refuse.
pub fn topic_key<M: RosMessage>(domain: u32, topic: &str) -> Result<String> {
    check_name("topic", topic, true)?;
    let name = topic.trim_start_matches('/');
    Ok(format!(
        "{domain}/{name}/{}/{}",
        M::dds_name(),
        M::type_hash()
    ))
}

/// `/` → `%`, and `%` alone for an empty name.
fn mangle(name: &str) -> String {
    if name.is_empty() {
        "%".to_string()
    } else {
        name.replace('/', "%")
    }
}

/// A node, as liveliness tokens name it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Node {
    /// ROS domain id.
    pub domain: u32,
    /// The Zenoh session's id, in hex.
    pub session: String,
    /// The node's id within the session.
    pub id: u32,
    /// Its namespace (`/` for none).
    pub namespace: String,
    /// Its name.
    pub name: String,
}

impl Node {
    /// A node of `name` in `namespace`.
    ///
    /// # Errors
    ///
    /// [`Error::BadName`] for a name or namespace ROS 2 would refuse, or a
    /// session id that is not hex.
    pub fn new(domain: u32, session: &str, id: u32, namespace: &str, name: &str) -> Result<Self> {
        check_name("node name", name, false)?;
        if namespace != "/" && !namespace.is_empty() {
            check_name("namespace", namespace, true)?;
        }
        if session.is_empty() || !session.chars().all(|c| c.is_ascii_hexdigit()) {
            return Err(Error::BadName {
                what: "session id",
                name: session.to_string(),
                reason: "must be hex digits",
            });
        }
        Ok(Self {
            domain,
            session: session.to_string(),
            id,
            namespace: if namespace.is_empty() {
                "/".into()
            } else {
                namespace.to_string()
            },
            name: name.to_string(),
        })
    }

    fn prefix(&self, entity: u32, kind: &str) -> String {
        // The enclave is unset: "/", mangled like the namespace.
        format!(
            "@ros2_lv/{}/{}/{}/{entity}/{kind}/%/{}/{}",
            self.domain,
            self.session,
            self.id,
            mangle(&self.namespace),
            self.name
        )
    }

    /// The node's own liveliness token.
    pub fn token(&self) -> String {
        self.prefix(self.id, "NN")
    }

    /// The token of a publisher or subscription of the node, entity `id`,
    /// on `topic` (fully qualified) of `M`.
    ///
    /// # Errors
    ///
    /// [`Error::BadName`] for a topic name ROS 2 would refuse.
    pub fn entity_token<M: RosMessage>(
        &self,
        entity: u32,
        kind: EntityKind,
        topic: &str,
        qos: &Qos,
    ) -> Result<String> {
        check_name("topic", topic, true)?;
        Ok(format!(
            "{}/{}/{}/{}/{}",
            self.prefix(entity, kind.tag()),
            mangle(topic),
            M::dds_name(),
            M::type_hash(),
            qos.to_keyexpr()
        ))
    }
}

/// The attachment of one sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attachment {
    /// The publisher's sequence number, from 1.
    pub sequence: i64,
    /// When it was sent, ns since the epoch.
    pub source_time_ns: i64,
    /// The publisher's id.
    pub gid: [u8; 16],
}

impl Attachment {
    /// Bytes on the wire: 8 + 8 + 1 + 16.
    pub const LEN: usize = 33;

    /// The attachment's bytes.
    pub fn to_bytes(&self) -> [u8; Self::LEN] {
        let mut out = [0; Self::LEN];
        out[..8].copy_from_slice(&self.sequence.to_le_bytes());
        out[8..16].copy_from_slice(&self.source_time_ns.to_le_bytes());
        out[16] = 16;
        out[17..].copy_from_slice(&self.gid);
        out
    }

    /// From an attachment's bytes.
    ///
    /// # Errors
    ///
    /// [`Error::Malformed`] for another length or a gid length other than 16.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let bad = |at, reason| Error::Malformed {
            what: "attachment",
            at,
            reason,
        };
        if bytes.len() != Self::LEN {
            return Err(bad(bytes.len().min(Self::LEN), "not 33 bytes"));
        }
        if bytes[16] != 16 {
            return Err(bad(16, "a gid length other than 16"));
        }
        let mut word = [0; 8];
        word.copy_from_slice(&bytes[..8]);
        let sequence = i64::from_le_bytes(word);
        word.copy_from_slice(&bytes[8..16]);
        let mut gid = [0; 16];
        gid.copy_from_slice(&bytes[17..]);
        Ok(Self {
            sequence,
            source_time_ns: i64::from_le_bytes(word),
            gid,
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::msg::JointState;

    const HASH: &str = "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e";

    #[test]
    fn data_keys_in_the_documented_format() {
        assert_eq!(
            topic_key::<JointState>(0, "/joint_states").unwrap(),
            format!("0/joint_states/sensor_msgs::msg::dds_::JointState_/{HASH}")
        );
        assert_eq!(
            topic_key::<JointState>(7, "/robot1/hand/targets").unwrap(),
            format!("7/robot1/hand/targets/sensor_msgs::msg::dds_::JointState_/{HASH}")
        );
        assert_eq!(qualified("/robot1", "targets").unwrap(), "/robot1/targets");
        assert_eq!(qualified("", "targets").unwrap(), "/targets");
        assert_eq!(qualified("/", "targets").unwrap(), "/targets");
        assert_eq!(qualified("/x", "/abs").unwrap(), "/abs");
        for bad in ["", "/", "a//b", "a/", "1a", "a*", "a/$b", "a b", "**", "é"] {
            assert!(topic_key::<JointState>(0, bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn names_longer_than_ros_2_takes_are_refused() {
        let longest = format!("/{}", "a".repeat(MAX_TOPIC_LENGTH - 1));
        assert!(topic_key::<JointState>(0, &longest).is_ok());
        let e = topic_key::<JointState>(0, &format!("{longest}b")).unwrap_err();
        assert!(e.to_string().contains("247 characters"), "{e}");
        // Quoted in part only.
        assert!(e.to_string().len() < 200, "{e}");
        // A namespace and a topic each short enough, too long together.
        let half = "a".repeat(200);
        assert!(qualified(&format!("/{half}"), &half).is_err());
        assert!(qualified("/robot1", &half).is_ok());
        let name = "n".repeat(MAX_NODE_NAME_LENGTH);
        assert!(Node::new(0, "ab", 0, "/", &name).is_ok());
        assert!(Node::new(0, "ab", 0, "/", &format!("{name}n")).is_err());
        assert!(Node::new(0, "ab", 0, &format!("/{}", "s".repeat(300)), "n").is_err());
    }

    #[test]
    fn liveliness_tokens_as_the_design_document_shows_them() {
        // The document's listener/talker tokens have this shape; ours
        // differ only in the type, hash and QoS.
        let node = Node::new(2, "8b20917502ee955ac4476e0266340d5c", 0, "/", "talker").unwrap();
        assert_eq!(
            node.token(),
            "@ros2_lv/2/8b20917502ee955ac4476e0266340d5c/0/0/NN/%/%/talker"
        );
        let depth_7 = Qos {
            depth: 7,
            ..Qos::default()
        };
        assert_eq!(depth_7.to_keyexpr(), "::,7:,:,:,,");
        assert_eq!(Qos::default().to_keyexpr(), "::,10:,:,:,,");
        assert_eq!(Qos::commands().to_keyexpr(), "2::,1:,:,:,,");
        assert_eq!(
            node.entity_token::<JointState>(10, EntityKind::Publisher, "/chatter", &depth_7)
                .unwrap(),
            format!(
                "@ros2_lv/2/8b20917502ee955ac4476e0266340d5c/0/10/MP/%/%/talker/%chatter/sensor_msgs::msg::dds_::JointState_/{HASH}/::,7:,:,:,,"
            )
        );
        let ns = Node::new(0, "ab", 3, "/robot1/left", "hand").unwrap();
        assert_eq!(ns.token(), "@ros2_lv/0/ab/3/3/NN/%/%robot1%left/hand");
        assert!(Node::new(0, "xyz", 0, "/", "n").is_err());
        assert!(Node::new(0, "ab", 0, "/", "a/b").is_err());
        assert!(Node::new(0, "ab", 0, "/bad//ns", "n").is_err());
    }

    #[test]
    fn attachments_round_trip_and_refuse_other_shapes() {
        let a = Attachment {
            sequence: 42,
            source_time_ns: 1_700_000_000_123_456_789,
            gid: [7; 16],
        };
        let bytes = a.to_bytes();
        assert_eq!(&bytes[..8], &[42, 0, 0, 0, 0, 0, 0, 0]);
        assert_eq!(bytes[16], 16);
        assert_eq!(Attachment::from_bytes(&bytes).unwrap(), a);
        assert!(Attachment::from_bytes(&bytes[..32]).is_err());
        let mut wrong = bytes;
        wrong[16] = 8;
        assert!(Attachment::from_bytes(&wrong).is_err());
    }
}
