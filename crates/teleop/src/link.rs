//! The link itself, on Zenoh (feature `zenoh`): sessions with multicast
//! scouting off unless asked for, the operator's target publisher and the
//! robot's subscriber, each announced by rmw_zenoh's liveliness tokens so
//! that a ROS 2 graph lists them.

use crate::deadman::{Deadman, LinkState, Verdict};
use crate::error::{Error, Result};
use crate::keys::{Attachment, EntityKind, Node, Qos, qualified, topic_key};
use crate::msg::{DiagnosticArray, DiagnosticStatus, JointState, Level, RosMessage, Time};
use crate::seal::{MAX_ATTACHMENT_LEN, Refused, Seal, dictionary};
use std::path::{Path, PathBuf};
use std::sync::Arc;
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
    /// A shared-secret file (Zenoh's user/password dictionary: lines of
    /// `user:password`, readable by its owner only). With it the session
    /// proves the first line's credentials to the peers it connects to and
    /// accepts only peers that prove one of the file's lines; the same
    /// file goes on both machines. See [`open`].
    pub secret_file: Option<PathBuf>,
    /// Certificates for `tls/` endpoints: the link encrypted, the
    /// listener proven to the connecting side, and with
    /// [`Tls::mutual`] the connecting side to the listener.
    pub tls: Option<Tls>,
}

/// TLS for a link's `tls/HOST:PORT` endpoints (Zenoh's TLS transport,
/// rustls): PEM files.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Tls {
    /// The certificate of the authority that signed the peers'
    /// certificates: a connecting side accepts a listener only with a
    /// certificate it signed for the endpoint's host name or address.
    pub ca: PathBuf,
    /// This side's certificate and private key: needed to listen, and
    /// with [`Tls::mutual`] to connect. The key must be readable by its
    /// owner only.
    pub identity: Option<(PathBuf, PathBuf)>,
    /// Mutual TLS, set on both sides: the listener admits only peers
    /// with a certificate the authority signed, and the connecting side
    /// presents its own.
    pub mutual: bool,
}

impl Default for LinkConfig {
    /// No endpoints, no multicast, domain 0, namespace `/phalanx`, no
    /// secret.
    fn default() -> Self {
        Self {
            listen: Vec::new(),
            connect: Vec::new(),
            multicast_scouting: false,
            domain: 0,
            namespace: "/phalanx".into(),
            secret_file: None,
            tls: None,
        }
    }
}

impl LinkConfig {
    /// A robot's config: listen on TCP `host:port`, the rest default.
    ///
    /// ```
    /// use phalanx_teleop::link::LinkConfig;
    /// let robot = LinkConfig::listening_on("127.0.0.1", 7447);
    /// let operator = LinkConfig::connecting_to("127.0.0.1", 7447);
    /// assert_eq!(robot.listen, ["tcp/127.0.0.1:7447"]);
    /// assert_eq!(operator.connect, robot.listen);
    /// assert!(robot.listens_beyond_loopback().is_none());
    /// ```
    pub fn listening_on(host: &str, port: u16) -> Self {
        Self {
            listen: vec![tcp(host, port)],
            ..Self::default()
        }
    }

    /// An operator's config: connect to TCP `host:port`, the rest default.
    pub fn connecting_to(host: &str, port: u16) -> Self {
        Self {
            connect: vec![tcp(host, port)],
            ..Self::default()
        }
    }

    /// The first endpoint listened on beyond loopback, which lets other
    /// machines in: a robot should listen there only with a
    /// [`LinkConfig::secret_file`].
    pub fn listens_beyond_loopback(&self) -> Option<&str> {
        self.listen
            .iter()
            .map(String::as_str)
            .find(|e| !is_loopback(e))
    }
}

/// A Zenoh TCP endpoint; IPv6 addresses go in brackets.
fn tcp(host: &str, port: u16) -> String {
    if host.contains(':') && !host.starts_with('[') {
        format!("tcp/[{host}]:{port}")
    } else {
        format!("tcp/{host}:{port}")
    }
}

/// Whether an endpoint such as `tcp/127.0.0.1:7447` or `tcp/[::1]:7447`
/// is on loopback only (`localhost` counts; other host names do not).
pub fn is_loopback(endpoint: &str) -> bool {
    let address = endpoint.split_once('/').map_or(endpoint, |(_, a)| a);
    let host = address.rsplit_once(':').map_or(address, |(h, _)| h);
    let host = host.trim_start_matches('[').trim_end_matches(']');
    host == "localhost"
        || host
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// The largest shared-secret file read, bytes.
const MAX_SECRET_BYTES: u64 = 64 * 1024;

/// A shared-secret file's text and what it holds: `f` of its
/// dictionary (every line `user:password`, see [`dictionary`]). On Unix
/// the file must not be open to group or others, as ssh asks of keys.
fn read_secret<T>(path: &Path, f: impl FnOnce(&str) -> Result<T, String>) -> Result<T> {
    let bad = |reason: String| Error::Secret {
        path: path.display().to_string(),
        reason,
    };
    let text = phalanx_math::persist::read_private(path, MAX_SECRET_BYTES)
        .map_err(|e| bad(e.to_string()))?;
    f(&text).map_err(bad)
}

/// The first line's credentials, which a session proves to its peers.
fn first_line(text: &str) -> Result<(String, String), String> {
    let lines = dictionary(text)?;
    Ok((lines[0].0.to_string(), lines[0].1.to_string()))
}

/// The TLS part of a session's configuration, after checking that the
/// endpoints and the files agree: `tls/` endpoints need [`Tls`], a
/// listener its identity, and private keys must be private.
fn tls_settings(config: &LinkConfig) -> Result<Vec<(&'static str, String)>> {
    let endpoints = || config.listen.iter().chain(&config.connect);
    let uses_tls = endpoints().any(|e| e.starts_with("tls/"));
    let bad = |path: &Path, reason: String| Error::Tls {
        path: path.display().to_string(),
        reason,
    };
    let Some(tls) = &config.tls else {
        if let Some(e) = endpoints().find(|e| e.starts_with("tls/")) {
            return Err(Error::BadName {
                what: "endpoint",
                name: e.clone(),
                reason: "a tls/ endpoint needs the TLS certificates (LinkConfig::tls, --tls-ca)",
            });
        }
        return Ok(Vec::new());
    };
    if !uses_tls {
        return Err(Error::BadName {
            what: "endpoint",
            name: endpoints().next().cloned().unwrap_or_default(),
            reason: "TLS certificates are given, so the endpoints must be tls/HOST:PORT",
        });
    }
    let path = |p: &Path| -> Result<String> {
        let text = p
            .to_str()
            .ok_or_else(|| bad(p, "the path is not UTF-8".into()))?;
        // Zenoh reads the file; a missing one is named here, not there.
        std::fs::metadata(p).map_err(|e| bad(p, e.to_string()))?;
        Ok(serde_json::Value::from(text).to_string())
    };
    let mut out = vec![("transport/link/tls/root_ca_certificate", path(&tls.ca)?)];
    match &tls.identity {
        Some((certificate, key)) => {
            phalanx_math::persist::read_private(key, MAX_SECRET_BYTES)
                .map_err(|e| bad(key, e.to_string()))?;
            let (certificate, key) = (path(certificate)?, path(key)?);
            out.extend([
                ("transport/link/tls/listen_certificate", certificate.clone()),
                ("transport/link/tls/listen_private_key", key.clone()),
                ("transport/link/tls/connect_certificate", certificate),
                ("transport/link/tls/connect_private_key", key),
            ]);
        }
        None => {
            if let Some(e) = config.listen.iter().find(|e| e.starts_with("tls/")) {
                return Err(Error::BadName {
                    what: "endpoint",
                    name: e.clone(),
                    reason: "listening on TLS needs a certificate and its private key",
                });
            }
            if tls.mutual {
                return Err(bad(
                    &tls.ca,
                    "mutual TLS needs this side's certificate and private key too".into(),
                ));
            }
        }
    }
    out.push(("transport/link/tls/enable_mtls", tls.mutual.to_string()));
    out.push(("transport/link/tls/verify_name_on_connect", "true".into()));
    Ok(out)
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
/// With a [`LinkConfig::secret_file`], Zenoh's user/password
/// authentication is on: a listening session sends each connecting one a
/// random challenge, answered with an HMAC of it under the password (the
/// password never crosses the link), and refuses a peer without a
/// matching line before any message is exchanged. It authenticates the
/// connecting side; it does not encrypt.
///
/// With [`LinkConfig::tls`] and `tls/` endpoints the link is TLS
/// (rustls): encrypted, the listener proven to the connecting side by its
/// certificate, and with [`Tls::mutual`] the connecting side to the
/// listener. The two combine: TLS hides and protects the traffic, the
/// secret names who may drive the hand.
///
/// # Errors
///
/// [`Error::BadName`] for a malformed endpoint, or `tls/` endpoints and
/// certificates that disagree; [`Error::Secret`] for a secret file that
/// cannot be used; [`Error::Tls`] for a certificate or key file that
/// cannot; [`Error::Link`] when Zenoh refuses the configuration or
/// cannot listen.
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
    // Each target leaves in its own batch (express); Zenoh's 2 queued
    // batches let a sender stalled for 2-3 ms drop targets. 16 (its most)
    // hold 16 ms of TELESAR V's 1 kHz, under the deadman's 20 ms for
    // stale, so a short stall delays targets instead of losing them.
    set(&mut z, "transport/link/tx/queue/size/data", "16")?;
    // A message larger than any this link sends is dropped by Zenoh before
    // it is put together: a 24 MB JointState costs no memory.
    set(
        &mut z,
        "transport/link/rx/max_message_size",
        &MAX_MESSAGE_BYTES.to_string(),
    )?;
    for (key, value) in tls_settings(config)? {
        set(&mut z, key, &value)?;
    }
    if let Some(path) = &config.secret_file {
        let (user, password) = read_secret(path, first_line)?;
        let quoted = |text: &str| serde_json::Value::from(text).to_string();
        let file = path.to_str().ok_or_else(|| Error::Secret {
            path: path.display().to_string(),
            reason: "the path is not UTF-8".into(),
        })?;
        set(&mut z, "transport/auth/usrpwd/user", &quoted(&user))?;
        set(&mut z, "transport/auth/usrpwd/password", &quoted(&password))?;
        set(
            &mut z,
            "transport/auth/usrpwd/dictionary_file",
            &quoted(file),
        )?;
    }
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

/// A node of the link: the liveliness token that names it in the ROS 2
/// graph, and the ids of its entities.
#[derive(Debug)]
pub struct LinkNode {
    node: Node,
    _token: LivelinessToken,
    next_entity: u32,
    /// With a secret: what seals the entities' samples and opens others'.
    seal: Option<Arc<Seal>>,
}

impl LinkNode {
    /// Announces node `name` (as `operator` or `robot`) in the configured
    /// namespace.
    ///
    /// # Errors
    ///
    /// [`Error::BadName`] for a bad name or namespace; [`Error::Link`]
    /// when Zenoh refuses the token.
    pub fn new(session: &zenoh::Session, config: &LinkConfig, name: &str) -> Result<Self> {
        let seal = match &config.secret_file {
            Some(path) => Some(Arc::new(read_secret(path, Seal::new)?)),
            None => None,
        };
        let node = Node::new(
            config.domain,
            &session_id(session),
            0,
            &config.namespace,
            name,
        )?;
        let token = session
            .liveliness()
            .declare_token(node.token())
            .wait()
            .map_err(link_error("liveliness token"))?;
        Ok(Self {
            node,
            _token: token,
            next_entity: 1,
            seal,
        })
    }

    fn entity<M: RosMessage>(
        &mut self,
        session: &zenoh::Session,
        kind: EntityKind,
        topic: &str,
        qos: &Qos,
    ) -> Result<(String, LivelinessToken)> {
        let id = self.next_entity;
        self.next_entity += 1;
        let token = self.node.entity_token::<M>(id, kind, topic, qos)?;
        let declared = session
            .liveliness()
            .declare_token(token.clone())
            .wait()
            .map_err(link_error("liveliness token"))?;
        Ok((token, declared))
    }
}

/// Publishes messages of type `M` on one topic, each with rmw_zenoh's
/// attachment (sequence number from 1, send time, publisher id), sealed
/// when the link has a secret ([`crate::seal`]).
#[derive(Debug)]
pub struct TopicPublisher<M> {
    publisher: Publisher<'static>,
    key: String,
    seal: Option<Arc<Seal>>,
    sequence: i64,
    gid: [u8; 16],
    _token: LivelinessToken,
    _message: core::marker::PhantomData<M>,
}

impl<M: RosMessage> TopicPublisher<M> {
    /// Declares the publisher of `topic` (relative to the namespace) for
    /// `node`. Commands-style QoS (best effort, keep last 1) drops a sample
    /// rather than wait when the link is congested.
    ///
    /// # Errors
    ///
    /// [`Error::BadName`] for a bad topic; [`Error::Link`] when Zenoh
    /// refuses a declaration.
    pub fn new(
        session: &zenoh::Session,
        config: &LinkConfig,
        node: &mut LinkNode,
        topic: &str,
        qos: &Qos,
    ) -> Result<Self> {
        let topic = qualified(&config.namespace, topic)?;
        let key = topic_key::<M>(config.domain, &topic)?;
        let (token, declared) = node.entity::<M>(session, EntityKind::Publisher, &topic, qos)?;
        let congestion = if qos.reliable {
            CongestionControl::Block
        } else {
            CongestionControl::Drop
        };
        let publisher = session
            .declare_publisher(key.clone())
            .congestion_control(congestion)
            .express(true)
            .wait()
            .map_err(link_error("declare publisher"))?;
        Ok(Self {
            publisher,
            key,
            seal: node.seal.clone(),
            sequence: 0,
            gid: gid_of(&token),
            _token: declared,
            _message: core::marker::PhantomData,
        })
    }

    /// Publishes `message`, stamped `now_ns` (ns since the epoch) in the
    /// attachment.
    ///
    /// # Errors
    ///
    /// As [`RosMessage::to_cdr`]; [`Error::Link`] when the session is
    /// closed.
    pub fn publish(&mut self, message: &M, now_ns: i64) -> Result<()> {
        let bytes = message.to_cdr()?;
        self.sequence += 1;
        let attachment = Attachment {
            sequence: self.sequence,
            source_time_ns: now_ns,
            gid: self.gid,
        };
        let attachment = match &self.seal {
            Some(seal) => seal.seal(&self.key, &attachment, &bytes),
            None => attachment.to_bytes().to_vec(),
        };
        self.publisher
            .put(bytes)
            .attachment(attachment)
            .wait()
            .map_err(link_error("put"))
    }

    /// Messages published so far.
    pub fn sent(&self) -> i64 {
        self.sequence
    }
}

/// One message as it arrived.
#[derive(Debug, Clone, PartialEq)]
pub struct Received<M> {
    /// The sample's attachment: publisher id, sequence and send time.
    pub attachment: Attachment,
    /// The sender: the publisher id, bound to the user whose password
    /// sealed it when the link has a secret.
    pub sender: [u8; 16],
    /// With a secret, the user whose password sealed the sample.
    pub user: Option<Arc<str>>,
    /// The message.
    pub message: M,
}

/// Receives messages of type `M` from one topic.
#[derive(Debug)]
pub struct TopicSubscriber<M> {
    subscriber: Subscriber<FifoChannelHandler<Sample>>,
    _token: LivelinessToken,
    /// Samples that did not decode.
    pub malformed: u64,
    /// Samples dropped undecoded for their size.
    pub oversized: u64,
    /// With a secret, samples dropped for a seal that is missing or does
    /// not check: written by a publisher without the user's password.
    pub forged: u64,
    seal: Option<Arc<Seal>>,
    max_bytes: usize,
    _message: core::marker::PhantomData<M>,
}

impl<M: RosMessage> TopicSubscriber<M> {
    /// Declares the subscriber of `topic` (relative to the namespace) for
    /// `node`.
    ///
    /// # Errors
    ///
    /// [`Error::BadName`] for a bad topic; [`Error::Link`] when Zenoh
    /// refuses a declaration.
    pub fn new(
        session: &zenoh::Session,
        config: &LinkConfig,
        node: &mut LinkNode,
        topic: &str,
        qos: &Qos,
    ) -> Result<Self> {
        let topic = qualified(&config.namespace, topic)?;
        let key = topic_key::<M>(config.domain, &topic)?;
        let (_, declared) = node.entity::<M>(session, EntityKind::Subscription, &topic, qos)?;
        let subscriber = session
            .declare_subscriber(key)
            .wait()
            .map_err(link_error("declare subscriber"))?;
        Ok(Self {
            subscriber,
            _token: declared,
            malformed: 0,
            oversized: 0,
            forged: 0,
            seal: node.seal.clone(),
            max_bytes: MAX_MESSAGE_BYTES,
            _message: core::marker::PhantomData,
        })
    }

    /// The same dropping, undecoded, every sample over `max_bytes` (and
    /// counting it in `oversized`), so that none costs more than a message
    /// of its topic can need.
    pub fn with_max_bytes(mut self, max_bytes: usize) -> Self {
        self.max_bytes = max_bytes.min(MAX_MESSAGE_BYTES);
        self
    }

    /// The next message waiting, if any, without blocking. Samples that do
    /// not decode are counted in `malformed` and skipped; at most `limit`
    /// are looked at per call.
    pub fn try_next(&mut self, limit: usize) -> Option<Received<M>> {
        for _ in 0..limit {
            if let (_, Some(received)) = self.poll()? {
                return Some(received);
            }
        }
        None
    }

    /// One sample, without blocking: `None` when none is waiting, else
    /// what it cost in bytes ([`sample_cost`]) and the message, `None`
    /// for one dropped (counted in `malformed`, `oversized` or `forged`).
    pub fn poll(&mut self) -> Option<(usize, Option<Received<M>>)> {
        let sample = self.subscriber.try_recv().ok().flatten()?;
        let cost = sample_cost(
            sample.payload().len().min(self.max_bytes),
            sample.attachment().map_or(0, |a| a.len()),
        );
        Some((cost, self.decode(&sample)))
    }

    /// The next message, waiting at most `timeout` (an hour at most) for
    /// it; as [`TopicSubscriber::try_next`], at most `limit` samples are
    /// looked at.
    pub fn next_timeout(
        &mut self,
        timeout: std::time::Duration,
        limit: usize,
    ) -> Option<Received<M>> {
        let wait = timeout.min(std::time::Duration::from_secs(3600));
        let deadline = std::time::Instant::now() + wait;
        for _ in 0..limit {
            let sample = self.subscriber.recv_deadline(deadline).ok().flatten()?;
            if let Some(received) = self.decode(&sample) {
                return Some(received);
            }
        }
        None
    }

    fn decode(&mut self, sample: &Sample) -> Option<Received<M>> {
        let attachment = sample.attachment().map(|a| a.to_bytes());
        let attachment = attachment.as_deref().unwrap_or_default();
        if sample.payload().len() > self.max_bytes || attachment.len() > MAX_ATTACHMENT_LEN {
            self.oversized += 1;
            return None;
        }
        let payload = sample.payload().to_bytes();
        let opened = match &self.seal {
            Some(seal) => seal
                .open(sample.key_expr().as_str(), attachment, &payload)
                .map(|s| (s.attachment, s.sender, Some(s.user))),
            // rmw_zenoh reads the first 33 bytes and ignores the rest.
            None => attachment
                .get(..Attachment::LEN)
                .and_then(|a| Attachment::from_bytes(a).ok())
                .map(|a| (a, a.gid, None))
                .ok_or(Refused::Malformed),
        };
        let decoded = opened.and_then(|(attachment, sender, user)| {
            M::from_cdr(&payload)
                .map(|message| Received {
                    attachment,
                    sender,
                    user,
                    message,
                })
                .map_err(|_| Refused::Malformed)
        });
        match decoded {
            Ok(received) => return Some(received),
            Err(Refused::Malformed) => self.malformed += 1,
            Err(Refused::Unsealed | Refused::UnknownUser | Refused::BadTag) => self.forged += 1,
        }
        None
    }
}

/// Largest message a link's session takes, bytes: Zenoh drops larger
/// ones unassembled. A JointState of a thousand joints fits.
pub const MAX_MESSAGE_BYTES: usize = 1 << 20;

/// What one sample costs a tick beyond its bytes: taking it from the
/// queue and counting it, so that a flood of tiny samples is bounded too.
pub const SAMPLE_COST: usize = 256;

/// The bytes of samples [`RobotLink::step`] takes per tick, each charged
/// [`sample_cost`]: about 250 tiny samples, or 90 targets of a 16-joint
/// hand.
pub const TICK_BYTES: usize = 64 * 1024;

/// What a sample of `payload` bytes (as far as it is decoded) with an
/// attachment of `attachment` bytes costs a tick.
pub fn sample_cost(payload: usize, attachment: usize) -> usize {
    SAMPLE_COST + payload + attachment.min(MAX_ATTACHMENT_LEN)
}

/// The largest CDR `JointState` a hand of joints `names` needs, bytes:
/// the names, and positions, velocities and efforts for each, with a
/// kilobyte for the header, its frame id and alignment.
pub fn max_joint_state_bytes(names: &[String]) -> usize {
    let named: usize = names.iter().map(|n| n.len() + 8).sum();
    1024 + named + 3 * 8 * names.len()
}

/// The topic targets travel on, under the configured namespace.
pub const TARGETS: &str = "joint_targets";

/// The topic the robot reports its commanded positions on.
pub const STATES: &str = "joint_states";

/// The topic of the robot's link quality and faults.
pub const DIAGNOSTICS: &str = "diagnostics";

/// The topic of what the robot hand's fingers touch, for force feedback
/// to the operator's glove: a `JointState` naming [`FINGERS`], each
/// finger's `effort` its contact as a share of its limit (0 free, 1 at
/// its limit; NaN when the hand has no reading).
pub const CONTACT: &str = "contact";

/// The names of a contact message, thumb to little.
pub const FINGERS: [&str; 5] = ["thumb", "index", "middle", "ring", "little"];

/// The operator's end: its node, and joint targets published as
/// `JointState` on `<namespace>/joint_targets`.
#[derive(Debug)]
pub struct TargetPublisher {
    _node: LinkNode,
    targets: TopicPublisher<JointState>,
    names: Vec<String>,
}

impl TargetPublisher {
    /// Announces node `operator` and declares the publisher of targets for
    /// joints `names`.
    ///
    /// # Errors
    ///
    /// [`Error::BadName`] for a bad namespace; [`Error::Link`] when Zenoh
    /// refuses a declaration.
    pub fn new(session: &zenoh::Session, config: &LinkConfig, names: Vec<String>) -> Result<Self> {
        let mut node = LinkNode::new(session, config, "operator")?;
        let targets = TopicPublisher::new(session, config, &mut node, TARGETS, &Qos::commands())?;
        Ok(Self {
            _node: node,
            targets,
            names,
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
        let msg = JointState {
            stamp: Time::from_nanos(now_ns),
            name: self.names.clone(),
            position: positions.to_vec(),
            ..JointState::default()
        };
        self.targets.publish(&msg, now_ns)
    }

    /// Targets sent so far.
    pub fn sent(&self) -> i64 {
        self.targets.sent()
    }
}

/// One target as the robot received it.
pub type ReceivedTarget = Received<JointState>;

/// The robot's end of the targets: `JointState` from
/// `<namespace>/joint_targets`.
pub type TargetSubscriber = TopicSubscriber<JointState>;

impl TopicSubscriber<JointState> {
    /// Announces node `robot` and declares the subscriber of targets.
    ///
    /// # Errors
    ///
    /// As [`TopicSubscriber::new`].
    pub fn targets(session: &zenoh::Session, config: &LinkConfig) -> Result<(LinkNode, Self)> {
        let mut node = LinkNode::new(session, config, "robot")?;
        let sub = Self::new(session, config, &mut node, TARGETS, &Qos::commands())?;
        Ok((node, sub))
    }
}

/// A sender's id as diagnostics and summaries write it: 32 hex digits.
pub fn id_hex(id: &[u8; 16]) -> String {
    id.iter().map(|b| format!("{b:02x}")).collect()
}

/// Who holds the hand, as diagnostic values: `sender`, the id in hex,
/// and with a secret `user`, whose password sealed its targets.
fn holder_values(holder: Option<([u8; 16], Option<&str>)>) -> Vec<(String, String)> {
    let Some((id, user)) = holder else {
        return Vec::new();
    };
    let user = user.map(|u| ("user".to_string(), u.to_string()));
    std::iter::once(("sender".to_string(), id_hex(&id)))
        .chain(user)
        .collect()
}

/// How a deadman state reads in diagnostics.
fn level_of(state: LinkState) -> Level {
    match state {
        LinkState::Engaged => Level::Ok,
        LinkState::Resuming => Level::Warn,
        LinkState::Holding | LinkState::Ramping => Level::Error,
    }
}

/// The robot's end: targets in, the deadman's command out, and the hand's
/// commanded positions (`joint_states`) and link quality (`diagnostics`)
/// back to the operator on [`RobotLink::report`].
#[derive(Debug)]
pub struct RobotLink {
    _node: LinkNode,
    targets: TopicSubscriber<JointState>,
    states: TopicPublisher<JointState>,
    diagnostics: TopicPublisher<DiagnosticArray>,
    contact: TopicPublisher<JointState>,
    deadman: Deadman,
    names: Vec<String>,
    /// A target's positions in the hand's order.
    ordered: Vec<f64>,
    misnamed: u64,
    /// The user that sealed the targets of the sender holding the hand.
    holder: Option<Arc<str>>,
    /// With a secret: each user's latest send time taken, ns, so that a
    /// recording of its earlier targets is not taken again (one entry per
    /// user of the file at most: only sealed samples add one).
    latest: Vec<(Arc<str>, i64)>,
    replayed: u64,
}

/// `positions` (one per `named`) in the order of the hand's joints
/// `names`, into `out`: a joint the message does not name keeps its
/// value in `held`, the last target. False, and `out` unspecified, when the
/// message names no joint, a joint twice, or one the hand does not have,
/// or gives another number of positions than names.
fn by_name(
    names: &[String],
    named: &[String],
    positions: &[f64],
    held: &[f64],
    out: &mut Vec<f64>,
) -> bool {
    out.clear();
    if named.len() != positions.len() || named.is_empty() || named.len() > names.len() {
        return false;
    }
    if named == names {
        out.extend_from_slice(positions);
        return true;
    }
    out.extend_from_slice(held);
    // At most as many names as the hand's joints: comparing each with the
    // ones before it costs no allocation on the control thread.
    for (i, (name, &p)) in named.iter().zip(positions).enumerate() {
        let Some(k) = names.iter().position(|n| n == name) else {
            return false;
        };
        if named[..i].contains(name) {
            return false;
        }
        out[k] = p;
    }
    true
}

impl RobotLink {
    /// Announces node `robot` with its subscriber of targets and its two
    /// publishers; `deadman` keeps the hand of joints `names`.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] when `names` and the deadman's joints
    /// differ; as [`TopicSubscriber::new`] and [`TopicPublisher::new`].
    pub fn new(
        session: &zenoh::Session,
        config: &LinkConfig,
        names: Vec<String>,
        deadman: Deadman,
    ) -> Result<Self> {
        phalanx_math::check::same_len("joint names", deadman.command().len(), names.len())?;
        let mut node = LinkNode::new(session, config, "robot")?;
        let targets = TopicSubscriber::new(session, config, &mut node, TARGETS, &Qos::commands())?
            .with_max_bytes(max_joint_state_bytes(&names));
        let states = TopicPublisher::new(session, config, &mut node, STATES, &Qos::default())?;
        let diagnostics =
            TopicPublisher::new(session, config, &mut node, DIAGNOSTICS, &Qos::default())?;
        let contact = TopicPublisher::new(session, config, &mut node, CONTACT, &Qos::commands())?;
        Ok(Self {
            _node: node,
            targets,
            states,
            diagnostics,
            contact,
            deadman,
            ordered: Vec::with_capacity(names.len()),
            names,
            misnamed: 0,
            holder: None,
            latest: Vec::new(),
            replayed: 0,
        })
    }

    /// One control tick at `now` (the robot's monotonic clock, s): takes
    /// the samples waiting, good or not, up to [`TICK_BYTES`] of them
    /// (each charged [`sample_cost`]), and returns the command, rad.
    /// Targets' send times are their attachments' (ns). A sample over
    /// [`max_joint_state_bytes`] of this hand is dropped before it is
    /// decoded, so a tick's work is bounded in bytes whatever arrives.
    ///
    /// A target's positions go to the joints its names name, in any
    /// order; joints it does not name hold their last target. A target
    /// that names a joint the hand lacks, or one twice, is dropped and
    /// counted ([`RobotLink::misnamed`]): a publisher for another hand
    /// cannot drive this one.
    pub fn step(&mut self, now: f64) -> &[f64] {
        let mut spent = 0;
        // Each sample costs at least SAMPLE_COST: at most 256 a tick.
        while spent < TICK_BYTES {
            let Some((cost, next)) = self.targets.poll() else {
                break;
            };
            spent += cost;
            // A bad sample is skipped, not the end of the tick's drain.
            let Some(t) = next else {
                continue;
            };
            let held = self.deadman.target();
            let (named, positions) = (&t.message.name, &t.message.position);
            if !by_name(&self.names, named, positions, held, &mut self.ordered) {
                self.misnamed += 1;
                continue;
            }
            let stamp = t.attachment.source_time_ns;
            let latest = t.user.as_ref().map(|user| {
                let at = self.latest.iter().position(|(u, _)| u == user);
                at.unwrap_or_else(|| {
                    self.latest.push((user.clone(), i64::MIN));
                    self.latest.len() - 1
                })
            });
            if latest.is_some_and(|k| stamp <= self.latest[k].1) {
                self.replayed += 1;
                continue;
            }
            let sent = stamp as f64 * 1e-9;
            let sequence = u64::try_from(t.attachment.sequence).unwrap_or(0);
            let verdict = self
                .deadman
                .on_target(now, t.sender, sequence, sent, &self.ordered);
            if verdict == Verdict::Accepted {
                if let Some(k) = latest {
                    self.latest[k].1 = stamp;
                }
                self.holder = t.user;
            }
        }
        self.deadman.tick(now)
    }

    /// Targets dropped for their joint names: a name the hand does not
    /// have, a name twice, none at all, or names and positions of
    /// different lengths.
    pub fn misnamed(&self) -> u64 {
        self.misnamed
    }

    /// The deadman: state, command, statistics.
    pub fn deadman(&self) -> &Deadman {
        &self.deadman
    }

    /// Samples on the targets' topic that did not decode.
    pub fn malformed(&self) -> u64 {
        self.targets.malformed
    }

    /// Samples on the targets' topic dropped undecoded for their size.
    pub fn oversized(&self) -> u64 {
        self.targets.oversized
    }

    /// With a secret, samples on the targets' topic whose seal was
    /// missing or did not check.
    pub fn forged(&self) -> u64 {
        self.targets.forged
    }

    /// With a secret, sealed targets sent no later than the latest taken
    /// from their user: a recording played again, or one that arrived
    /// after a newer one.
    pub fn replayed(&self) -> u64 {
        self.replayed
    }

    /// Who holds the hand: the sender whose targets the deadman takes,
    /// and with a secret the user whose password sealed them.
    pub fn holder(&self) -> Option<([u8; 16], Option<&str>)> {
        let id = self.deadman.sender()?;
        Some((id, self.holder.as_deref()))
    }

    /// Publishes the commanded positions and the link's state, stamped
    /// `wall_ns` (ns since the epoch).
    ///
    /// # Errors
    ///
    /// [`Error::Link`] when the session is closed.
    pub fn report(&mut self, wall_ns: i64) -> Result<()> {
        self.report_with(wall_ns, Vec::new())
    }

    /// Publishes each finger's contact (thumb to little) as a share of its
    /// limit on [`CONTACT`], stamped `wall_ns`: a value that is not finite
    /// goes as NaN (no reading), the rest clamped to `0..=1`.
    ///
    /// # Errors
    ///
    /// [`Error::Link`] when the session is closed.
    pub fn report_contact(&mut self, shares: &[f64; 5], wall_ns: i64) -> Result<()> {
        let effort = shares
            .iter()
            .map(|s| {
                if s.is_finite() {
                    s.clamp(0.0, 1.0)
                } else {
                    f64::NAN
                }
            })
            .collect();
        let message = JointState {
            stamp: Time::from_nanos(wall_ns),
            name: FINGERS.map(String::from).to_vec(),
            effort,
            ..JointState::default()
        };
        self.contact.publish(&message, wall_ns)
    }

    /// As [`RobotLink::report`], with more statuses after the link's: the
    /// servo board's faults, a sensor's.
    ///
    /// # Errors
    ///
    /// [`Error::Link`] when the session is closed.
    pub fn report_with(&mut self, wall_ns: i64, more: Vec<DiagnosticStatus>) -> Result<()> {
        let stamp = Time::from_nanos(wall_ns);
        let state = JointState {
            stamp,
            name: self.names.clone(),
            position: self.deadman.command().to_vec(),
            ..JointState::default()
        };
        self.states.publish(&state, wall_ns)?;
        let s = self.deadman.stats();
        let values = [
            ("accepted", s.accepted),
            ("stale", s.stale),
            ("out_of_order", s.out_of_order),
            ("other_sender", s.other_sender),
            ("malformed", s.malformed + self.targets.malformed),
            ("misnamed", self.misnamed),
            ("oversized", self.targets.oversized),
            ("forged", self.targets.forged),
            ("replayed", self.replayed),
            ("timeouts", s.timeouts),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .chain(holder_values(self.holder()))
        .collect();
        let link = DiagnosticStatus {
            level: level_of(self.deadman.state()),
            name: "phalanx/link".into(),
            message: format!("{:?}", self.deadman.state()),
            hardware_id: String::new(),
            values,
        };
        let diagnostics = DiagnosticArray {
            stamp,
            status: std::iter::once(link).chain(more).collect(),
            ..DiagnosticArray::default()
        };
        self.diagnostics.publish(&diagnostics, wall_ns)
    }
}

/// The operator's end: targets out, and the hand's state and link quality
/// as the robot last reported them.
#[derive(Debug)]
pub struct OperatorLink {
    targets: TargetPublisher,
    states: TopicSubscriber<JointState>,
    diagnostics: TopicSubscriber<DiagnosticArray>,
    contact: TopicSubscriber<JointState>,
    /// The robot's latest contact not yet taken.
    fresh_contact: Option<[f64; 5]>,
    /// Contact messages dropped for names other than [`FINGERS`] or
    /// another number of efforts.
    pub bad_contacts: u64,
    /// The hand's last reported positions, rad.
    pub hand: Option<JointState>,
    /// The robot's last reported link status.
    pub link: Option<DiagnosticStatus>,
    /// The other statuses of the robot's last report (its servo board's).
    pub hardware: Vec<DiagnosticStatus>,
}

impl OperatorLink {
    /// Announces node `operator` with its publisher of targets for joints
    /// `names` and its two subscribers.
    ///
    /// # Errors
    ///
    /// As [`TopicSubscriber::new`] and [`TopicPublisher::new`].
    pub fn new(session: &zenoh::Session, config: &LinkConfig, names: Vec<String>) -> Result<Self> {
        let mut targets = TargetPublisher::new(session, config, names)?;
        let node = &mut targets._node;
        let states = TopicSubscriber::new(session, config, node, STATES, &Qos::default())?;
        let diagnostics =
            TopicSubscriber::new(session, config, node, DIAGNOSTICS, &Qos::default())?;
        let contact = TopicSubscriber::new(session, config, node, CONTACT, &Qos::commands())?
            .with_max_bytes(max_joint_state_bytes(&FINGERS.map(String::from)));
        Ok(Self {
            targets,
            states,
            diagnostics,
            contact,
            fresh_contact: None,
            bad_contacts: 0,
            hand: None,
            link: None,
            hardware: Vec::new(),
        })
    }

    /// Sends one target, rad, stamped `now_ns`.
    ///
    /// # Errors
    ///
    /// As [`TargetPublisher::send`].
    pub fn send(&mut self, positions: &[f64], now_ns: i64) -> Result<()> {
        self.targets.send(positions, now_ns)
    }

    /// The robot's latest contact (thumb to little, shares; NaN for no
    /// reading) if one came since the last call.
    pub fn take_contact(&mut self) -> Option<[f64; 5]> {
        self.fresh_contact.take()
    }

    /// Takes the robot's reports waiting (at most `limit` of each) into
    /// [`OperatorLink::hand`], [`OperatorLink::link`] and the contact
    /// [`OperatorLink::take_contact`] gives.
    pub fn poll(&mut self, limit: usize) {
        for _ in 0..limit {
            let Some(r) = self.contact.try_next(1) else {
                break;
            };
            match <[f64; 5]>::try_from(r.message.effort.as_slice()) {
                Ok(shares) if r.message.name.iter().eq(FINGERS.iter()) => {
                    self.fresh_contact = Some(shares);
                }
                _ => self.bad_contacts += 1,
            }
        }
        for _ in 0..limit {
            match self.states.try_next(1) {
                Some(r) => self.hand = Some(r.message),
                None => break,
            }
        }
        for _ in 0..limit {
            match self.diagnostics.try_next(1) {
                Some(r) => {
                    let mut statuses = r.message.status.into_iter();
                    self.link = statuses.next();
                    self.hardware = statuses.collect();
                }
                None => break,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_go_to_joints_by_name() {
        let hand: Vec<String> = ["a", "b", "c"].map(String::from).to_vec();
        let s = |names: &[&str]| names.iter().map(|n| n.to_string()).collect::<Vec<_>>();
        let held = [0.5, 0.6, 0.7];
        let mut out = Vec::new();
        let mut order = |named: &[&str], positions: &[f64]| {
            by_name(&hand, &s(named), positions, &held, &mut out).then(|| out.clone())
        };
        assert_eq!(
            order(&["a", "b", "c"], &[1.0, 2.0, 3.0]),
            Some(vec![1.0, 2.0, 3.0])
        );
        assert_eq!(
            order(&["c", "a", "b"], &[3.0, 1.0, 2.0]),
            Some(vec![1.0, 2.0, 3.0])
        );
        // Missing joints hold their last target.
        assert_eq!(order(&["b"], &[2.0]), Some(vec![0.5, 2.0, 0.7]));
        // Strangers, repeats, nothing, and counts that disagree.
        for (named, positions) in [
            (&["a", "x"][..], &[1.0, 2.0][..]),
            (&["a", "a"], &[1.0, 2.0]),
            (&[], &[]),
            (&["a", "b"], &[1.0]),
            (&["a", "b", "c", "d"], &[1.0, 2.0, 3.0, 4.0]),
        ] {
            assert_eq!(order(named, positions), None, "{named:?}");
        }
    }

    #[test]
    fn only_loopback_endpoints_count_as_loopback() {
        for e in [
            "tcp/127.0.0.1:7447",
            "tcp/127.8.0.1:7447",
            "tcp/[::1]:7447",
            "tcp/localhost:7447",
        ] {
            assert!(is_loopback(e), "{e}");
        }
        for e in [
            "tcp/0.0.0.0:7447",
            "tcp/[::]:7447",
            "tcp/192.168.1.20:7447",
            "tcp/robot.local:7447",
            "tcp/127.0.0.1.evil:7447",
        ] {
            assert!(!is_loopback(e), "{e}");
        }
    }

    #[test]
    fn the_first_endpoint_beyond_loopback_is_named() {
        let mut c = LinkConfig {
            listen: vec!["tcp/127.0.0.1:7447".into()],
            ..LinkConfig::default()
        };
        assert_eq!(c.listens_beyond_loopback(), None);
        c.listen.push("tcp/0.0.0.0:7448".into());
        c.listen.push("tcp/192.168.1.20:7449".into());
        assert_eq!(c.listens_beyond_loopback(), Some("tcp/0.0.0.0:7448"));
    }
}
