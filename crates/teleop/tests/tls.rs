//! The link on Zenoh's TLS transport over 127.0.0.1, with certificates
//! the test makes for itself (rcgen): targets cross only to a listener
//! whose certificate the operator's authority signed; with mutual TLS
//! only from an operator with a certificate of its own; TLS and the
//! shared secret together; and a relay recording the bytes shows the
//! joint names in clear over TCP and nowhere over TLS. Bounded: every
//! wait has a deadline.

#![cfg(all(feature = "zenoh", unix))]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use phalanx_teleop::link::{LinkConfig, TargetPublisher, TargetSubscriber, Tls, open};
use phalanx_teleop::zenoh::Wait;
use phalanx_testkit::tls::Authority;
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A directory of the test's own.
fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("phalanx-tls-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Whether a target from `operator` reaches a robot listening with
/// `robot` within `wait`.
fn delivered(robot: &LinkConfig, operator: &LinkConfig, wait: Duration) -> bool {
    let robot_session = open(robot).unwrap();
    let (_node, mut targets) = TargetSubscriber::targets(&robot_session, robot).unwrap();
    let operator_session = open(operator).unwrap();
    let names = vec!["thumb_servo".to_string()];
    let mut publisher = TargetPublisher::new(&operator_session, operator, names).unwrap();
    let deadline = Instant::now() + wait;
    let mut got = false;
    while Instant::now() < deadline && !got {
        publisher.send(&[0.1], 1).unwrap();
        got = targets
            .next_timeout(Duration::from_millis(20), 10)
            .is_some();
    }
    drop(publisher);
    operator_session.close().wait().unwrap();
    robot_session.close().wait().unwrap();
    got
}

fn listening(port: u16, tls: Tls) -> LinkConfig {
    LinkConfig {
        listen: vec![format!("tls/127.0.0.1:{port}")],
        tls: Some(tls),
        ..LinkConfig::default()
    }
}

fn connecting(port: u16, tls: Tls) -> LinkConfig {
    LinkConfig {
        connect: vec![format!("tls/127.0.0.1:{port}")],
        tls: Some(tls),
        ..LinkConfig::default()
    }
}

#[test]
fn targets_cross_only_to_a_listener_the_authority_signed() {
    let d = dir("server");
    let (ours, theirs) = (Authority::new(&d, "ours"), Authority::new(&d, "theirs"));
    let robot = |port| {
        listening(
            port,
            Tls {
                ca: ours.ca(),
                identity: Some(ours.identity("robot")),
                mutual: false,
            },
        )
    };
    let trusting = |ca: PathBuf, port| {
        connecting(
            port,
            Tls {
                ca,
                identity: None,
                mutual: false,
            },
        )
    };
    let port = phalanx_testkit::free_port();
    assert!(delivered(
        &robot(port),
        &trusting(ours.ca(), port),
        Duration::from_secs(5)
    ));
    // An operator that trusts another authority refuses the robot.
    let port = phalanx_testkit::free_port();
    assert!(!delivered(
        &robot(port),
        &trusting(theirs.ca(), port),
        Duration::from_millis(1500)
    ));
    // Plain TCP to a TLS listener reaches nothing.
    let port = phalanx_testkit::free_port();
    let plain = LinkConfig::connecting_to("127.0.0.1", port);
    assert!(!delivered(
        &robot(port),
        &plain,
        Duration::from_millis(1500)
    ));
    std::fs::remove_dir_all(d).unwrap();
}

#[test]
fn with_mutual_tls_only_an_operator_with_a_signed_certificate_reaches_the_robot() {
    let d = dir("mutual");
    let (ours, theirs) = (Authority::new(&d, "ours"), Authority::new(&d, "theirs"));
    let robot = |port| {
        listening(
            port,
            Tls {
                ca: ours.ca(),
                identity: Some(ours.identity("robot")),
                mutual: true,
            },
        )
    };
    let operator = |identity: Option<(PathBuf, PathBuf)>, port| {
        connecting(
            port,
            Tls {
                ca: ours.ca(),
                mutual: identity.is_some(),
                identity,
            },
        )
    };
    let port = phalanx_testkit::free_port();
    let signed = Some(ours.identity("operator"));
    assert!(delivered(
        &robot(port),
        &operator(signed, port),
        Duration::from_secs(5)
    ));
    // No certificate, or one another authority signed.
    for identity in [None, Some(theirs.identity("stranger"))] {
        let port = phalanx_testkit::free_port();
        let shown = format!("{identity:?}");
        assert!(
            !delivered(
                &robot(port),
                &operator(identity, port),
                Duration::from_millis(1500)
            ),
            "{shown}"
        );
    }
    std::fs::remove_dir_all(d).unwrap();
}

/// A relay on 127.0.0.1 from `listen` to `to`, keeping every byte the
/// operator's side sends.
fn recording_relay(to: u16) -> (u16, Arc<Mutex<Vec<u8>>>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    let seen = Arc::new(Mutex::new(Vec::new()));
    let record = seen.clone();
    std::thread::spawn(move || {
        // One connection: the operator's.
        let Ok((mut from, _)) = listener.accept() else {
            return;
        };
        let mut upstream = TcpStream::connect(("127.0.0.1", to)).unwrap();
        let (mut back_from, mut back_to) =
            (upstream.try_clone().unwrap(), from.try_clone().unwrap());
        std::thread::spawn(move || {
            let _ = std::io::copy(&mut back_from, &mut back_to);
        });
        let mut buf = [0u8; 4096];
        while let Ok(n) = from.read(&mut buf) {
            if n == 0 || upstream.write_all(&buf[..n]).is_err() {
                break;
            }
            let mut seen = record.lock().unwrap();
            if seen.len() < 1 << 20 {
                seen.extend_from_slice(&buf[..n]);
            }
        }
    });
    (port, seen)
}

/// What crosses a recording relay between an operator and a robot of
/// `robot`'s kind on `scheme`: whether a target arrived, and the bytes.
fn through_relay(scheme: &str, tls: Option<(Tls, Tls)>, secret: Option<&Path>) -> (bool, Vec<u8>) {
    let robot_port = phalanx_testkit::free_port();
    let (relay_port, seen) = recording_relay(robot_port);
    let (robot_tls, operator_tls) = tls.unzip();
    let robot = LinkConfig {
        listen: vec![format!("{scheme}/127.0.0.1:{robot_port}")],
        tls: robot_tls,
        secret_file: secret.map(Path::to_path_buf),
        ..LinkConfig::default()
    };
    let operator = LinkConfig {
        connect: vec![format!("{scheme}/127.0.0.1:{relay_port}")],
        tls: operator_tls,
        secret_file: secret.map(Path::to_path_buf),
        ..LinkConfig::default()
    };
    let got = delivered(&robot, &operator, Duration::from_secs(5));
    let bytes = seen.lock().unwrap().clone();
    (got, bytes)
}

fn contains(haystack: &[u8], needle: &[u8]) -> bool {
    haystack.windows(needle.len()).any(|w| w == needle)
}

#[test]
fn over_tls_the_wire_shows_nothing_and_the_secret_still_gates() {
    let d = dir("wire");
    let ours = Authority::new(&d, "ours");
    let secret = d.join("secret");
    phalanx_testkit::private_file(&secret, "operator:correct horse\n");
    let pair = || {
        let robot = Tls {
            ca: ours.ca(),
            identity: Some(ours.identity("robot")),
            mutual: false,
        };
        let operator = Tls {
            ca: ours.ca(),
            identity: None,
            mutual: false,
        };
        (robot, operator)
    };
    // The relay's address is 127.0.0.1 too, so the robot's certificate
    // matches the operator's endpoint.
    let (plain_got, plain) = through_relay("tcp", None, None);
    assert!(plain_got);
    assert!(
        contains(&plain, b"thumb_servo"),
        "plain TCP shows the names"
    );
    let (tls_got, sealed) = through_relay("tls", Some(pair()), Some(&secret));
    assert!(tls_got, "TLS and the secret together deliver");
    assert!(sealed.len() > 1000, "{} bytes", sealed.len());
    assert!(!contains(&sealed, b"thumb_servo"));
    assert!(!contains(&sealed, b"joint_targets"));
    assert!(
        !contains(&sealed, b"operator"),
        "the secret's user is hidden"
    );
    std::fs::remove_dir_all(d).unwrap();
}

#[test]
fn endpoints_and_certificates_that_disagree_are_refused_by_name() {
    let d = dir("refused");
    let ours = Authority::new(&d, "ours");
    let identity = ours.identity("robot");
    let tls = |identity| Tls {
        ca: ours.ca(),
        identity,
        mutual: false,
    };
    let message = |config: LinkConfig| open(&config).err().unwrap().to_string();
    // A tls/ endpoint without certificates.
    let bare = LinkConfig {
        listen: vec!["tls/127.0.0.1:1".into()],
        ..LinkConfig::default()
    };
    assert!(message(bare).contains("needs the TLS certificates"));
    // Certificates for a tcp/ link.
    let tcp = LinkConfig {
        tls: Some(tls(Some(identity.clone()))),
        ..LinkConfig::listening_on("127.0.0.1", 1)
    };
    assert!(message(tcp).contains("must be tls/HOST:PORT"));
    // Listening without an identity.
    assert!(message(listening(1, tls(None))).contains("needs a certificate and its private key"));
    // A private key others can read, and a missing authority.
    std::fs::set_permissions(
        &identity.1,
        std::os::unix::fs::PermissionsExt::from_mode(0o644),
    )
    .unwrap();
    let open_key = message(listening(1, tls(Some(identity.clone()))));
    assert!(
        open_key.contains("chmod 600") && open_key.contains("robot.key"),
        "{open_key}"
    );
    let missing = Tls {
        ca: d.join("nowhere.pem"),
        ..tls(None)
    };
    assert!(message(connecting(1, missing)).contains("nowhere.pem"));
    let mutual_without_identity = Tls {
        mutual: true,
        ..tls(None)
    };
    assert!(message(connecting(1, mutual_without_identity)).contains("mutual TLS needs"));
    std::fs::remove_dir_all(d).unwrap();
}
