//! A TCP proxy of the tests' own on 127.0.0.1, between the operator and
//! the robot. Zenoh's TCP stream is a sequence of batches, each after its
//! length in two little-endian bytes; the proxy reads the operator's
//! stream batch by batch and passes, drops or swaps whole batches, after
//! an adjustable delay, or cuts every connection and refuses new ones
//! until told otherwise. The robot's replies pass untouched. Shared by the
//! fault tests and the latency bench.

#![allow(clippy::unwrap_used, dead_code)]

use std::io::{Read, Write};
use std::net::{Shutdown, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU8, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::time::{Duration, Instant};

/// What happens to the operator's batches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub(crate) enum Fate {
    /// Every batch passes.
    Pass,
    /// Every third batch is lost.
    DropEveryThird,
    /// Every batch is lost; the connection stays open.
    DropAll,
    /// Batches pass in swapped pairs: the second of each pair first.
    SwapPairs,
}

impl Fate {
    fn from_u8(v: u8) -> Self {
        [
            Self::Pass,
            Self::DropEveryThird,
            Self::DropAll,
            Self::SwapPairs,
        ]
        .into_iter()
        .find(|f| *f as u8 == v)
        .unwrap_or(Self::Pass)
    }
}

/// What the proxy does with the operator's bytes.
#[derive(Clone, Default)]
pub(crate) struct Control {
    /// Extra delay of every batch towards the robot, µs.
    delay_us: Arc<AtomicU64>,
    /// The batches' [`Fate`].
    fate: Arc<AtomicU8>,
    /// Connections closed and new ones refused.
    cut: Arc<AtomicBool>,
    /// The open connections, to close on a cut.
    streams: Arc<Mutex<Vec<TcpStream>>>,
}

impl Control {
    /// Delays every later batch towards the robot by `delay`.
    pub(crate) fn delay(&self, delay: Duration) {
        self.delay_us
            .store(delay.as_micros() as u64, Ordering::SeqCst);
    }

    /// What happens to later batches.
    pub(crate) fn set_fate(&self, fate: Fate) {
        self.fate.store(fate as u8, Ordering::SeqCst);
    }

    /// Lets connections through again after a [`Control::cut`].
    pub(crate) fn restore(&self) {
        self.cut.store(false, Ordering::SeqCst);
    }

    /// Closes every connection and refuses new ones.
    pub(crate) fn cut(&self) {
        self.cut.store(true, Ordering::SeqCst);
        for s in self.streams.lock().unwrap().drain(..) {
            let _ = s.shutdown(Shutdown::Both);
        }
    }
}

/// Writes what `rx` brings to `to`, each piece at its due time.
fn writer(mut to: TcpStream, rx: mpsc::Receiver<(Instant, Vec<u8>)>) {
    while let Ok((due, bytes)) = rx.recv() {
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        if to.write_all(&bytes).is_err() {
            break;
        }
    }
    let _ = to.shutdown(Shutdown::Both);
}

/// The operator's stream, batch by batch, through the current fate and
/// delay.
fn batches(mut from: TcpStream, to: TcpStream, control: Control) {
    let (tx, rx) = mpsc::channel();
    let out = std::thread::spawn(move || writer(to, rx));
    let mut held: Option<Vec<u8>> = None;
    let mut count = 0u64;
    let mut length = [0u8; 2];
    while from.read_exact(&mut length).is_ok() {
        let mut batch = length.to_vec();
        batch.resize(2 + usize::from(u16::from_le_bytes(length)), 0);
        if from.read_exact(&mut batch[2..]).is_err() {
            break;
        }
        count += 1;
        let due = Instant::now() + Duration::from_micros(control.delay_us.load(Ordering::SeqCst));
        let fate = Fate::from_u8(control.fate.load(Ordering::SeqCst));
        let send = |bytes: Vec<u8>| tx.send((due, bytes)).is_ok();
        // A batch held for a swap goes first when the fate changes.
        if fate != Fate::SwapPairs && !held.take().is_none_or(send) {
            break;
        }
        let sent = match fate {
            Fate::Pass => send(batch),
            Fate::DropEveryThird => count.is_multiple_of(3) || send(batch),
            Fate::DropAll => true,
            Fate::SwapPairs => match held.take() {
                None => {
                    held = Some(batch);
                    true
                }
                Some(first) => send(batch) && send(first),
            },
        };
        if !sent {
            break;
        }
    }
    drop(tx);
    let _ = out.join();
}

/// Copies `from` to `to` as it comes.
fn raw(mut from: TcpStream, to: TcpStream) {
    let (tx, rx) = mpsc::channel();
    let out = std::thread::spawn(move || writer(to, rx));
    let mut buf = vec![0; 64 * 1024];
    while let Ok(n) = from.read(&mut buf) {
        if n == 0 || tx.send((Instant::now(), buf[..n].to_vec())).is_err() {
            break;
        }
    }
    drop(tx);
    let _ = out.join();
}

/// A proxy on a free port to `target`; returns its port.
pub(crate) fn proxy(target: u16, control: Control) -> u16 {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    std::thread::spawn(move || {
        for client in listener.incoming().flatten() {
            if control.cut.load(Ordering::SeqCst) {
                let _ = client.shutdown(Shutdown::Both);
                continue;
            }
            let Ok(server) = TcpStream::connect(("127.0.0.1", target)) else {
                continue;
            };
            let _ = client.set_nodelay(true);
            let _ = server.set_nodelay(true);
            {
                let mut open = control.streams.lock().unwrap();
                open.push(client.try_clone().unwrap());
                open.push(server.try_clone().unwrap());
            }
            let (c2, s2) = (client.try_clone().unwrap(), server.try_clone().unwrap());
            let control = control.clone();
            std::thread::spawn(move || batches(client, server, control));
            std::thread::spawn(move || raw(s2, c2));
        }
    });
    port
}
