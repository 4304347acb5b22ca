//! Target latency at TELESAR V's 1 kHz (the TELESAR V paper: a target every 1 ms), from
//! the operator's publish to the robot side's command (the target decoded
//! and through the deadman), on Zenoh over 127.0.0.1 and, as the floor,
//! on a plain TCP socket carrying the same bytes (CDR and attachment,
//! length-prefixed, `TCP_NODELAY`). Both ends are threads of this process,
//! so one monotonic clock times them.
//!
//! Zenoh runs three times: plain; with the shared secret (every target
//! sealed and checked, [`phalanx_teleop::seal`]); and on TLS with the
//! secret, the deployment docs/teleop.md recommends (certificates made
//! for the run).
//!
//! The return path for force feedback: the robot's contact at 1 kHz on
//! `contact`, taken by the operator's link, through the glove's force
//! law, its force line written to a pseudo-terminal and read at the
//! glove's end; from the robot's publish to the glove's read.
//!
//! A last run sends through a delaying TCP proxy (the fault tests'):
//! 100 ms of extra delay for 1.5 s, five times the deadman's 20 ms, and
//! prints when the deadman held, ramped, resumed and re-engaged.
//!
//! Run: `cargo bench -p phalanx-teleop --features zenoh --bench latency -- 60`
//! (seconds per transport; 10 by default).

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::print_stdout,
    missing_docs
)]

#[path = "../tests/support/proxy.rs"]
mod proxy;

use phalanx_teleop::Deadman;
use phalanx_teleop::keys::Attachment;
use phalanx_teleop::link::{LinkConfig, TargetPublisher, TargetSubscriber, Tls, open};
use phalanx_teleop::msg::{JointState, RosMessage};
use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const JOINTS: usize = 16;
const WARM_UP: usize = 500;

fn deadman(epoch: Instant) -> Deadman {
    let config = phalanx_teleop::presets::telesar::deadman_config(
        vec![0.0; JOINTS],
        vec![
            phalanx_math::Limits::same(phalanx_math::Rad(-2.0), phalanx_math::Rad(2.0)).unwrap();
            JOINTS
        ],
    );
    Deadman::new(config, &[0.0; JOINTS], epoch.elapsed().as_secs_f64()).unwrap()
}

/// Sends `count` targets, one per millisecond by absolute deadlines;
/// returns each one's send time by sequence number (from 1).
fn pace(epoch: Instant, count: usize, mut send: impl FnMut(u64)) -> Vec<Option<Duration>> {
    let mut sent = vec![None; count + 1];
    let start = Instant::now();
    for (k, at) in sent.iter_mut().enumerate().skip(1) {
        let due = start + Duration::from_millis(k as u64);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        *at = Some(epoch.elapsed());
        send(k as u64);
    }
    sent
}

fn stats(name: &str, sent: &[Option<Duration>], received: &[(u64, Duration)]) -> f64 {
    let mut lat: Vec<f64> = received
        .iter()
        .filter(|(seq, _)| *seq as usize > WARM_UP)
        .filter_map(|&(seq, at)| {
            Some((at - sent.get(seq as usize).copied().flatten()?).as_secs_f64() * 1e6)
        })
        .collect();
    lat.sort_by(f64::total_cmp);
    let expected = sent.len() - 1 - WARM_UP;
    let mut seen = vec![false; sent.len()];
    for &(seq, _) in received {
        if let Some(s) = seen.get_mut(seq as usize) {
            *s = true;
        }
    }
    let missing: Vec<usize> = (WARM_UP + 1..sent.len()).filter(|&k| !seen[k]).collect();
    if !missing.is_empty() {
        println!(
            "{name}: missing {} targets, the first at sequence numbers {:?}",
            missing.len(),
            &missing[..missing.len().min(10)]
        );
    }
    let q = |p: f64| lat[((lat.len() - 1) as f64 * p).round() as usize];
    println!(
        "{name}: {} of {expected} targets, median {:.0} µs, 99th percentile {:.0} µs, max {:.0} µs",
        lat.len(),
        q(0.5),
        q(0.99),
        lat[lat.len() - 1]
    );
    q(0.5)
}

fn target(seq: u64) -> Vec<f64> {
    (0..JOINTS)
        .map(|j| 0.5 * ((seq as f64) * 1e-3 + j as f64).sin())
        .collect()
}

/// How a Zenoh run is secured.
enum Security<'a> {
    Plain,
    Secret(&'a std::path::Path),
    TlsAndSecret(&'a std::path::Path, &'a phalanx_testkit::tls::Authority),
}

fn zenoh_run(epoch: Instant, count: usize, security: &Security) -> f64 {
    let port = phalanx_testkit::free_port();
    let (mut robot_config, mut operator_config) = (
        LinkConfig::listening_on("127.0.0.1", port),
        LinkConfig::connecting_to("127.0.0.1", port),
    );
    let name = match security {
        Security::Plain => "zenoh",
        Security::Secret(secret) => {
            robot_config.secret_file = Some(secret.to_path_buf());
            operator_config.secret_file = Some(secret.to_path_buf());
            "zenoh, secret (sealed)"
        }
        Security::TlsAndSecret(secret, authority) => {
            let endpoint = format!("tls/127.0.0.1:{port}");
            robot_config.listen = vec![endpoint.clone()];
            operator_config.connect = vec![endpoint];
            for (config, who) in [(&mut robot_config, "robot"), (&mut operator_config, "op")] {
                config.secret_file = Some(secret.to_path_buf());
                config.tls = Some(Tls {
                    ca: authority.ca(),
                    identity: Some(authority.identity(who)),
                    mutual: true,
                });
            }
            "zenoh, mutual TLS and secret"
        }
    };
    let robot_session = open(&robot_config).unwrap();
    let (_robot_node, mut sub) = TargetSubscriber::targets(&robot_session, &robot_config).unwrap();
    let done = Arc::new(AtomicBool::new(false));
    let stop = Arc::clone(&done);
    let robot = std::thread::spawn(move || {
        let mut d = deadman(epoch);
        let mut received = Vec::with_capacity(count + 1);
        while !stop.load(Ordering::Relaxed) {
            if let Some(t) = sub.next_timeout(Duration::from_millis(10), 100) {
                let now = epoch.elapsed().as_secs_f64();
                let sent = t.attachment.source_time_ns as f64 * 1e-9;
                d.on_target(
                    now,
                    t.sender,
                    t.attachment.sequence as u64,
                    sent,
                    &t.message.position,
                );
                d.tick(now);
                received.push((t.attachment.sequence as u64, epoch.elapsed()));
            }
        }
        received
    });
    let operator_session = open(&operator_config).unwrap();
    let names: Vec<String> = (0..JOINTS).map(|j| format!("j{j}")).collect();
    let mut publisher = TargetPublisher::new(&operator_session, &operator_config, names).unwrap();
    // Let the sessions find each other before the count starts.
    std::thread::sleep(Duration::from_millis(500));
    let sent = pace(epoch, count, |seq| {
        publisher
            .send(&target(seq), epoch.elapsed().as_nanos() as i64)
            .unwrap();
    });
    std::thread::sleep(Duration::from_millis(200));
    done.store(true, Ordering::Relaxed);
    let received = robot.join().unwrap();
    stats(name, &sent, &received)
}

/// 1 kHz through the proxy: clear for 2 s, 100 ms late for 1.5 s, clear
/// for 2.5 s; the robot ticks its deadman every millisecond and logs each
/// change of state.
fn proxy_run(epoch: Instant) {
    let robot_port = phalanx_testkit::free_port();
    let control = proxy::Control::default();
    let proxy_port = proxy::proxy(robot_port, control.clone());
    let robot_config = LinkConfig::listening_on("127.0.0.1", robot_port);
    let operator_config = LinkConfig::connecting_to("127.0.0.1", proxy_port);
    let robot_session = open(&robot_config).unwrap();
    let (_robot_node, mut sub) = TargetSubscriber::targets(&robot_session, &robot_config).unwrap();
    let done = Arc::new(AtomicBool::new(false));
    let stop = Arc::clone(&done);
    let robot = std::thread::spawn(move || {
        let mut d = deadman(epoch);
        let mut changes = vec![(epoch.elapsed(), d.state())];
        let mut next = Instant::now();
        while !stop.load(Ordering::Relaxed) {
            while let Some(t) = sub.try_next(100) {
                d.on_target(
                    epoch.elapsed().as_secs_f64(),
                    t.sender,
                    t.attachment.sequence as u64,
                    t.attachment.source_time_ns as f64 * 1e-9,
                    &t.message.position,
                );
            }
            d.tick(epoch.elapsed().as_secs_f64());
            if changes.last().is_some_and(|&(_, s)| s != d.state()) {
                changes.push((epoch.elapsed(), d.state()));
            }
            next += Duration::from_millis(1);
            if let Some(wait) = next.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
        (changes, d.stats())
    });
    let operator_session = open(&operator_config).unwrap();
    let names: Vec<String> = (0..JOINTS).map(|j| format!("j{j}")).collect();
    let mut publisher = TargetPublisher::new(&operator_session, &operator_config, names).unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let (mut delay_on, mut delay_off) = (Duration::ZERO, Duration::ZERO);
    let sent = pace(epoch, 6000, |seq| {
        if seq == 2000 {
            control.delay(Duration::from_millis(100));
            delay_on = epoch.elapsed();
        } else if seq == 3500 {
            control.delay(Duration::ZERO);
            delay_off = epoch.elapsed();
        }
        publisher
            .send(&target(seq), epoch.elapsed().as_nanos() as i64)
            .unwrap();
    });
    std::thread::sleep(Duration::from_millis(200));
    done.store(true, Ordering::Relaxed);
    let (changes, stats) = robot.join().unwrap();
    let config = phalanx_teleop::presets::telesar::deadman_config(
        vec![0.0; JOINTS],
        vec![
            phalanx_math::Limits::same(phalanx_math::Rad(-2.0), phalanx_math::Rad(2.0)).unwrap();
            JOINTS
        ],
    );
    println!(
        "through the proxy, 100 ms late from {:.3} s to {:.3} s (deadman: timeout {} ms, \
         hold {} ms, stale beyond {} ms, resume after {} good targets):",
        delay_on.as_secs_f64(),
        delay_off.as_secs_f64(),
        config.timeout * 1e3,
        config.hold * 1e3,
        config.max_delay * 1e3,
        config.resume_after
    );
    // Changes from the first target to the last one sent (the deadman
    // starts ramping, and holds once the sending ends).
    let first = sent[1].unwrap_or_default();
    let last = sent[sent.len() - 1].unwrap_or_default();
    for (at, state) in changes.iter().filter(|(at, _)| first <= *at && *at <= last) {
        let (from, what) = if *at >= delay_off {
            (delay_off, "after the delay ended")
        } else if *at >= delay_on {
            (delay_on, "after the delay began")
        } else {
            (first, "after the first target")
        };
        let ms = (*at - from).as_secs_f64() * 1e3;
        println!("  {state:?} {ms:.0} ms {what}");
    }
    println!(
        "  {} accepted, {} stale, {} timeouts",
        stats.accepted, stats.stale, stats.timeouts
    );
}

fn frame(seq: u64, epoch: Instant) -> Vec<u8> {
    let msg = JointState {
        name: (0..JOINTS).map(|j| format!("j{j}")).collect(),
        position: target(seq),
        ..JointState::default()
    };
    let cdr = msg.to_cdr().unwrap();
    let attachment = Attachment {
        sequence: seq as i64,
        source_time_ns: epoch.elapsed().as_nanos() as i64,
        gid: [1; 16],
    };
    let mut out = ((cdr.len() + Attachment::LEN) as u32)
        .to_le_bytes()
        .to_vec();
    out.extend_from_slice(&attachment.to_bytes());
    out.extend_from_slice(&cdr);
    out
}

fn tcp_run(epoch: Instant, count: usize) -> f64 {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let received = Arc::new(Mutex::new(Vec::with_capacity(count + 1)));
    let out = Arc::clone(&received);
    let robot = std::thread::spawn(move || {
        let (mut s, _) = listener.accept().unwrap();
        s.set_nodelay(true).unwrap();
        let mut d = deadman(epoch);
        let mut len = [0u8; 4];
        for _ in 0..count {
            if s.read_exact(&mut len).is_err() {
                break;
            }
            let mut body = vec![0; u32::from_le_bytes(len) as usize];
            s.read_exact(&mut body).unwrap();
            let a = Attachment::from_bytes(&body[..Attachment::LEN]).unwrap();
            let msg = JointState::from_cdr(&body[Attachment::LEN..]).unwrap();
            let now = epoch.elapsed().as_secs_f64();
            d.on_target(
                now,
                a.gid,
                a.sequence as u64,
                a.source_time_ns as f64 * 1e-9,
                &msg.position,
            );
            d.tick(now);
            out.lock()
                .unwrap()
                .push((a.sequence as u64, epoch.elapsed()));
        }
    });
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    s.set_nodelay(true).unwrap();
    let sent = pace(epoch, count, |seq| {
        s.write_all(&frame(seq, epoch)).unwrap();
    });
    robot.join().unwrap();
    let received = received.lock().unwrap().clone();
    stats("plain TCP (the floor)", &sent, &received)
}

/// The robot's contact at 1 kHz (its sequence number in the efforts) to
/// the glove's end of a pseudo-terminal.
fn contact_run(epoch: Instant, count: usize) -> f64 {
    use phalanx_control::{Contact, presets::glove_feedback};
    use phalanx_math::{Hand, Order};
    use phalanx_teleop::link::{OperatorLink, RobotLink};
    use phalanx_wire::alpha::{FORCE_MAX, Feedback};
    let port = phalanx_testkit::free_port();
    let robot_config = LinkConfig::listening_on("127.0.0.1", port);
    let operator_config = LinkConfig::connecting_to("127.0.0.1", port);
    let robot_session = open(&robot_config).unwrap();
    let names: Vec<String> = (0..JOINTS).map(|j| format!("j{j}")).collect();
    let mut robot =
        RobotLink::new(&robot_session, &robot_config, names.clone(), deadman(epoch)).unwrap();
    let operator_session = open(&operator_config).unwrap();
    let mut operator = OperatorLink::new(&operator_session, &operator_config, names).unwrap();
    let (mut glove_end, mut host_end) = serialport::TTYPort::pair().unwrap();
    use serialport::SerialPort as _;
    glove_end.set_timeout(Duration::from_millis(20)).unwrap();
    let done = Arc::new(AtomicBool::new(false));
    let stop = Arc::clone(&done);
    // The glove: the time each force line arrives.
    let glove = std::thread::spawn(move || {
        let mut reader = std::io::BufReader::new(glove_end);
        let (mut times, mut line) = (Vec::with_capacity(count), Vec::new());
        while !stop.load(Ordering::Relaxed) {
            match std::io::BufRead::read_until(&mut reader, b'\n', &mut line) {
                Ok(_) if line.ends_with(b"\n") => {
                    times.push(epoch.elapsed());
                    line.clear();
                }
                _ => {}
            }
        }
        times
    });
    // The operator: each contact through the law to the glove's port.
    let stop = Arc::clone(&done);
    let op = std::thread::spawn(move || {
        let mut law = glove_feedback::haptic_law(FORCE_MAX, epoch.elapsed().as_secs_f64()).unwrap();
        let (mut order, mut buf) = (Vec::with_capacity(count), [0u8; 64]);
        while !stop.load(Ordering::Relaxed) {
            operator.poll(10);
            let Some(shares) = operator.take_contact() else {
                std::thread::yield_now();
                continue;
            };
            order.push((shares[0] * 1e6).round() as u64);
            let contact = Hand::from_order(Order::ThumbToLittle, shares.map(Contact::Share));
            let forces = law.update(epoch.elapsed().as_secs_f64(), Some(&contact));
            let n = Feedback::Force(forces.into_order(Order::ThumbToLittle))
                .encode(&mut buf)
                .unwrap();
            host_end.write_all(&buf[..n]).unwrap();
        }
        order
    });
    std::thread::sleep(Duration::from_millis(500));
    let sent = pace(epoch, count, |seq| {
        let share = seq as f64 * 1e-6;
        robot
            .report_contact(
                &[share, 0.5, 0.5, 0.5, 0.5],
                epoch.elapsed().as_nanos() as i64,
            )
            .unwrap();
    });
    std::thread::sleep(Duration::from_millis(200));
    done.store(true, Ordering::Relaxed);
    let order = op.join().unwrap();
    let times = glove.join().unwrap();
    let received: Vec<(u64, Duration)> = order.into_iter().zip(times).collect();
    stats("contact, robot → operator → glove's port", &sent, &received)
}

fn main() {
    let seconds: f64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(10.0);
    let count = WARM_UP + (seconds * 1000.0) as usize;
    let epoch = Instant::now();
    println!(
        "{JOINTS} joints at 1 kHz, {seconds} s per transport, after {WARM_UP} warm-up targets"
    );
    let dir = std::env::temp_dir().join(format!("phalanx-latency-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let secret = dir.join("secret");
    phalanx_testkit::private_file(&secret, "operator:bench secret\n");
    let authority = phalanx_testkit::tls::Authority::new(&dir, "bench");
    let z = zenoh_run(epoch, count, &Security::Plain);
    let sealed = zenoh_run(epoch, count, &Security::Secret(&secret));
    let tls = zenoh_run(epoch, count, &Security::TlsAndSecret(&secret, &authority));
    let t = tcp_run(epoch, count);
    println!(
        "median ratios to plain TCP: zenoh {:.2}, sealed {:.2}, TLS and sealed {:.2}",
        z / t,
        sealed / t,
        tls / t
    );
    std::fs::remove_dir_all(dir).unwrap();
    contact_run(epoch, count);
    proxy_run(epoch);
}
