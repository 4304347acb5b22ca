//! The link itself, on Zenoh (feature `zenoh`): sessions with multicast
//! scouting off unless asked for, the operator's target publisher and the
//! robot's subscriber, each announced by rmw_zenoh's liveliness tokens so
//! that a ROS 2 graph lists them.

use crate::error::{Error, Result};
use crate::keys::{Attachment, EntityKind, Node, Qos, qualified, topic_key};
use crate::msg::{JointState, RosMessage, Time};
use zenoh::Wait;
use zenoh::handlers::FifoChannelHandler;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::Sample;

/// Where a session listens and what it connects to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkConfig {
    /// Endpoints to listen on, as `tcp/127.0.0.1:7447`.
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
    /// Find peers by UDP multicast too (off: only the endpoints above).
    pub multicast_scouting: bool,
    /// ROS domain id.
    pub domain: u32,
    /// ROS namespace of the topics and nodes, as `/phalanx`.
    pub namespace: String,
}

impl Default for LinkConfig {
    /// No endpoints, no multicast, domain 0, namespace `/phalanx`.
    fn default() -> Self {
        Self {
            listen: Vec::new(),
            connect: Vec::new(),
            multicast_scouting: false,
            domain: 0,
            namespace: "/phalanx".into(),
        }
    }
}

/// Zenoh's error as ours.
fn link_error(what: &'static str) -> impl Fn(zenoh::Error) -> Error {
    move |e| Error::Link {
        what,
        reason: e.to_string(),
    }
}

fn json_list(items: &[String]) -> Result<String> {
    for e in items {
        // Endpoints are `proto/address`; nothing that would escape JSON.
        if e.is_empty() || e.contains(['"', '\\']) || !e.contains('/') {
            return Err(Error::BadName {
                what: "endpoint",
                name: e.clone(),
                reason: "must look like tcp/127.0.0.1:7447",
            });
        }
    }
    let quoted: Vec<String> = items.iter().map(|e| format!("\"{e}\"")).collect();
    Ok(format!("[{}]", quoted.join(",")))
}

/// Opens a peer session with `config`'s endpoints.
///
/// # Errors
///
/// [`Error::BadName`] for a malformed endpoint; [`Error::Link`] when
/// Zenoh refuses the configuration or cannot listen.
pub fn open(config: &LinkConfig) -> Result<zenoh::Session> {
    let mut z = zenoh::Config::default();
    let set = |z: &mut zenoh::Config, key: &str, value: &str| {
        z.insert_json5(key, value)
            .map_err(link_error("configuration"))
    };
    set(&mut z, "mode", "\"peer\"")?;
    set(&mut z, "listen/endpoints", &json_list(&config.listen)?)?;
    set(&mut z, "connect/endpoints", &json_list(&config.connect)?)?;
    let multicast = if config.multicast_scouting {
        "true"
    } else {
        "false"
    };
    set(&mut z, "scouting/multicast/enabled", multicast)?;
    zenoh::open(z).wait().map_err(link_error("open"))
}

/// The session id as liveliness tokens write it.
fn session_id(session: &zenoh::Session) -> String {
    session.zid().to_string()
}

/// A publisher id for attachments: the first 16 bytes of the SHA-256 of
/// the publisher's liveliness token (rmw_zenoh uses an XXH3 of it; any
/// id that is the same for the same token and differs between tokens
/// does for ROS 2 echo).
fn gid_of(token: &str) -> [u8; 16] {
    use sha2::{Digest, Sha256};
    let digest = Sha256::digest(token.as_bytes());
    let mut gid = [0; 16];
    gid.copy_from_slice(&digest[..16]);
    gid
}

/// The operator's end: publishes joint targets as `JointState` on
/// `<namespace>/joint_targets`, one sample per [`TargetPublisher::send`].
#[derive(Debug)]
pub struct TargetPublisher {
    publisher: Publisher<'static>,
    names: Vec<String>,
    sequence: i64,
    gid: [u8; 16],
    _tokens: [LivelinessToken; 2],
}

/// The topic targets travel on, under the configured namespace.
pub const TARGETS: &str = "joint_targets";

impl TargetPublisher {
    /// Declares the publisher of targets for joints `names` on `session`.
    ///
    /// # Errors
    ///
    /// [`Error::BadName`] for a bad namespace; [`Error::Link`] when Zenoh
    /// refuses a declaration.
    pub fn new(session: &zenoh::Session, config: &LinkConfig, names: Vec<String>) -> Result<Self> {
        let topic = qualified(&config.namespace, TARGETS)?;
        let key = topic_key::<JointState>(config.domain, &topic)?;
        let node = Node::new(
            config.domain,
            &session_id(session),
            0,
            &config.namespace,
            "operator",
        )?;
        let entity =
            node.entity_token::<JointState>(1, EntityKind::Publisher, &topic, &Qos::commands())?;
        let publisher = session
            .declare_publisher(key)
            .congestion_control(CongestionControl::Drop)
            .express(true)
            .wait()
            .map_err(link_error("declare publisher"))?;
        let tokens =
            [node.token(), entity.clone()].map(|t| session.liveliness().declare_token(t).wait());
        let [a, b] = tokens;
        Ok(Self {
            publisher,
            names,
            sequence: 0,
            gid: gid_of(&entity),
            _tokens: [
                a.map_err(link_error("liveliness token"))?,
                b.map_err(link_error("liveliness token"))?,
            ],
        })
    }

    /// Sends one target, rad, stamped `now_ns` (ns since the epoch).
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] for another number of positions than
    /// joints; [`Error::Link`] when the session is closed.
    pub fn send(&mut self, positions: &[f64], now_ns: i64) -> Result<()> {
        phalanx_math::check::same_len("target positions", self.names.len(), positions.len())?;
        self.sequence += 1;
        let msg = JointState {
            stamp: Time::from_nanos(now_ns),
            frame_id: String::new(),
            name: self.names.clone(),
            position: positions.to_vec(),
            ..JointState::default()
        };
        let attachment = Attachment {
            sequence: self.sequence,
            source_time_ns: now_ns,
            gid: self.gid,
        };
        self.publisher
            .put(msg.to_cdr()?)
            .attachment(attachment.to_bytes().to_vec())
            .wait()
            .map_err(link_error("put"))
    }

    /// Targets sent so far.
    pub fn sent(&self) -> i64 {
        self.sequence
    }
}

/// One target as the robot received it.
#[derive(Debug, Clone, PartialEq)]
pub struct ReceivedTarget {
    /// The sample's attachment: sender, sequence and send time.
    pub attachment: Attachment,
    /// The message.
    pub message: JointState,
}

/// The robot's end: receives targets from `<namespace>/joint_targets`.
#[derive(Debug)]
pub struct TargetSubscriber {
    subscriber: Subscriber<FifoChannelHandler<Sample>>,
    _tokens: [LivelinessToken; 2],
    /// Samples that did not decode.
    pub malformed: u64,
}

impl TargetSubscriber {
    /// Declares the subscriber on `session`.
    ///
    /// # Errors
    ///
    /// [`Error::BadName`] for a bad namespace; [`Error::Link`] when Zenoh
    /// refuses a declaration.
    pub fn new(session: &zenoh::Session, config: &LinkConfig) -> Result<Self> {
        let topic = qualified(&config.namespace, TARGETS)?;
        let key = topic_key::<JointState>(config.domain, &topic)?;
        let node = Node::new(
            config.domain,
            &session_id(session),
            0,
            &config.namespace,
            "robot",
        )?;
        let entity =
            node.entity_token::<JointState>(1, EntityKind::Subscription, &topic, &Qos::commands())?;
        let subscriber = session
            .declare_subscriber(key)
            .wait()
            .map_err(link_error("declare subscriber"))?;
        let [a, b] = [node.token(), entity].map(|t| session.liveliness().declare_token(t).wait());
        Ok(Self {
            subscriber,
            _tokens: [
                a.map_err(link_error("liveliness token"))?,
                b.map_err(link_error("liveliness token"))?,
            ],
            malformed: 0,
        })
    }

    /// The next target waiting, if any, without blocking. Samples that do
    /// not decode are counted in [`TargetSubscriber::malformed`] and
    /// skipped; at most `limit` are looked at per call.
    pub fn try_next(&mut self, limit: usize) -> Option<ReceivedTarget> {
        for _ in 0..limit {
            let sample = self.subscriber.try_recv().ok().flatten()?;
            if let Some(target) = self.decode(&sample) {
                return Some(target);
            }
        }
        None
    }

    /// The next target, waiting at most `timeout` for it; as
    /// [`TargetSubscriber::try_next`], at most `limit` samples are looked
    /// at.
    pub fn next_timeout(
        &mut self,
        timeout: std::time::Duration,
        limit: usize,
    ) -> Option<ReceivedTarget> {
        let deadline = std::time::Instant::now() + timeout;
        for _ in 0..limit {
            let sample = self.subscriber.recv_deadline(deadline).ok().flatten()?;
            if let Some(target) = self.decode(&sample) {
                return Some(target);
            }
        }
        None
    }

    fn decode(&mut self, sample: &Sample) -> Option<ReceivedTarget> {
        let attachment = sample
            .attachment()
            .and_then(|a| Attachment::from_bytes(&a.to_bytes()).ok());
        let message = JointState::from_cdr(&sample.payload().to_bytes()).ok();
        let decoded = attachment
            .zip(message)
            .map(|(attachment, message)| ReceivedTarget {
                attachment,
                message,
            });
        if decoded.is_none() {
            self.malformed += 1;
        }
        decoded
    }
}
