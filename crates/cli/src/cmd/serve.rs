//! `phalanx serve`: the live console in a browser. A pipeline thread runs
//! the glove, the console of `phalanx-console` and the servo board; a
//! small web server (axum) serves the page and one WebSocket per page.
//!
//! The pipeline never waits for a page: it copies its state into a watch
//! channel at the screen's rate, a task turns the latest copy into JSON,
//! and each page's task sends the newest text it has (a slow page skips
//! frames; one that stops reading is dropped after [`SEND_TIMEOUT`]).
//! Requests reach the pipeline through a bounded queue, already parsed
//! and checked.

use super::{RunLimit, SourceArgs};
use anyhow::{Context, Result, bail};
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Query, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::serve::ListenerExt as _;
use phalanx::console::{Console, Hello, ProfileStore, Request, Settings, Snapshot};
use phalanx::io::Profile;
use phalanx::io::profile::output_index;
use phalanx::io::sim::{SimulatedGlove, SimulatedSource};
use phalanx::io::{Event, Frame, GloveSource, LivePipeline, ServoBridge};
use std::collections::HashMap;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, mpsc};
use std::time::{Duration, Instant};
use tokio::sync::{Notify, watch};

/// Run the live console in a browser.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  \
    phalanx serve --profile inmoov --simulate\n      \
    open http://127.0.0.1:8080/ ; a glove is simulated in the server\n  \
    phalanx serve --profile inmoov --port /dev/ttyACM0 --servo-port /dev/ttyUSB0\n  \
    phalanx serve --profile telesar --port /dev/ttyUSB0 --listen 0.0.0.0:8080 --allow-remote --token-file token.txt\n\n\
    Keys in the page: Space or Escape engages the emergency stop. Without\n\
    --servo-port no board is driven: the page's 3-D hand shows the commands,\n\
    to check a calibration before the robot is connected. Profiles saved in\n\
    the page are mappings for `phalanx map --mapping FILE`.")]
pub(crate) struct Args {
    /// A built-in profile or a profile file.
    #[arg(long)]
    profile: String,
    /// A mapping saved by `phalanx calibrate` or the page, instead of the
    /// profile's.
    #[arg(long)]
    mapping: Option<PathBuf>,
    #[command(flatten)]
    source: SourceArgs,
    /// Simulate the profile's glove inside the server instead of reading
    /// a port.
    #[arg(long, conflicts_with_all = ["port", "replay"])]
    simulate: bool,
    /// Frames per second of the simulated glove.
    #[arg(long, default_value_t = 50.0, requires = "simulate")]
    rate: f64,
    /// The servo board's serial port (none: no board is driven).
    #[arg(long)]
    servo_port: Option<String>,
    /// Address and port to serve on (port 0 picks a free one).
    #[arg(long, default_value = "127.0.0.1:8080")]
    listen: SocketAddr,
    /// Allow a --listen address other than loopback; needs --token-file.
    #[arg(long)]
    allow_remote: bool,
    /// A file holding the token pages must give (`?token=…`); its first
    /// line, 16 characters at least.
    #[arg(long)]
    token_file: Option<PathBuf>,
    /// The folder of profiles saved and loaded from the page.
    #[arg(long, default_value = "console-profiles")]
    profiles: PathBuf,
    /// Seconds an output takes to cross its whole range when the console
    /// hands over (mode switch, slider, calibration, release of the stop).
    #[arg(long, default_value_t = 1.0)]
    handover_s: f64,
    #[command(flatten)]
    limit: RunLimit,
}

/// The largest WebSocket frame read; larger ones end the connection.
const MAX_FRAME_BYTES: usize = 64 * 1024;
/// The most pages connected at once.
const MAX_CLIENTS: usize = 64;
/// A page whose socket does not take a frame in this time is dropped.
const SEND_TIMEOUT: Duration = Duration::from_secs(2);
/// Bytes the kernel may queue for one page.
const SEND_BUFFER: usize = 64 * 1024;
/// The shortest interval between screen updates: every frame of a 50 Hz
/// glove, one in 15 of a 1 kHz one.
const SCREEN_PERIOD: Duration = Duration::from_millis(15);
/// The most requests a page may send per second.
const MAX_REQUESTS_PER_S: u32 = 100;
/// Requests queued for the pipeline.
const REQUEST_QUEUE: usize = 64;
/// Requests of one page the pipeline has not answered yet; more are
/// refused at once. Its answer queue holds as many, so that no answer is
/// ever dropped.
const MAX_IN_FLIGHT: usize = 16;
/// The pipeline ticks at least this often when no frame arrives.
const IDLE_TICK: Duration = Duration::from_millis(20);

type Responder = tokio::sync::mpsc::Sender<String>;

/// What the web side shares.
struct Shared {
    page: String,
    /// The hello, its profile list made afresh for each page.
    hello: Hello,
    store: ProfileStore,
    token: Option<String>,
    frames: watch::Receiver<Arc<str>>,
    requests: mpsc::SyncSender<(Request, Responder)>,
    clients: AtomicUsize,
}

/// Runs `phalanx serve`.
pub(crate) fn run(args: &Args, json: bool) -> Result<()> {
    let token = match &args.token_file {
        Some(path) => Some(read_token(path)?),
        None => None,
    };
    let remote_allowed = args.allow_remote && token.is_some();
    if !(args.listen.ip().is_loopback() || remote_allowed) {
        bail!(
            "--listen {}: serving beyond this machine needs --allow-remote and a --token-file \
             (anyone who reaches the port can move the hand)",
            args.listen
        );
    }
    let profile = Profile::load(&args.profile)?;
    let mapping = profile.mapping(args.mapping.as_deref())?;
    let pipeline = LivePipeline::new(profile.glove.format()?, mapping.clone())?;
    let ok_angles = profile
        .calibration
        .ok_sign_deg
        .iter()
        .map(|(name, deg)| Ok((output_index(&mapping, name)?, *deg)))
        .collect::<Result<Vec<_>>>()?;
    let settings = Settings {
        handover_s: args.handover_s,
        ..Settings::default()
    };
    let store = ProfileStore::open(&args.profiles)?;
    let mut console = Console::new(pipeline, ok_angles, settings)?.with_store(store.clone());
    if console
        .pipeline()
        .mapping()
        .outputs()
        .iter()
        .any(|o| o.finger().is_some())
    {
        console = console.with_knowledge_base(phalanx::grasp::presets::inmoov::knowledge_base())?;
    }
    let bridge = match &args.servo_port {
        Some(port) => Some(profile.bridge.open(
            console.pipeline(),
            port,
            args.source.reset_wait_ms,
        )?),
        None => None,
    };
    let source: Box<dyn GloveSource + Send> = if args.simulate {
        let glove = SimulatedGlove::new(&profile, Some(&mapping), 2.0)?;
        Box::new(SimulatedSource::new(glove, args.rate)?)
    } else if args.source.port.is_none() && args.source.replay.is_none() {
        bail!("give the glove's --port, --replay a session file, or --simulate a glove");
    } else {
        args.source.open(&profile.glove)?
    };
    let hello = Hello::new(&console, &profile.name);
    // Bound before anything runs, so that a port in use is the first error.
    let listener = std::net::TcpListener::bind(args.listen)
        .with_context(|| format!("listening on {}", args.listen))?;
    listener.set_nonblocking(true)?;

    let (snapshot_tx, snapshot_rx) = watch::channel(Snapshot::default());
    let (frames_tx, frames_rx) = watch::channel(Arc::<str>::from(""));
    let (request_tx, request_rx) = mpsc::sync_channel(REQUEST_QUEUE);
    // The pipeline's end stops the server, and the server's the pipeline.
    let done = Arc::new(Notify::new());
    let server_gone = Arc::new(AtomicBool::new(false));
    let limit = args.limit;
    let (pipeline_done, stop) = (Arc::clone(&done), Arc::clone(&server_gone));
    let pipeline = std::thread::Builder::new()
        .name("pipeline".into())
        .spawn(move || {
            let ends = Ends { limit, stop };
            let result = run_pipeline(console, source, bridge, &request_rx, &snapshot_tx, &ends);
            pipeline_done.notify_one();
            result
        })?;

    let shared = Arc::new(Shared {
        page: phalanx::console::PAGE.to_string(),
        hello,
        store,
        token,
        frames: frames_rx,
        requests: request_tx,
        clients: AtomicUsize::new(0),
    });
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let served = runtime.block_on(async {
        let listener = tokio::net::TcpListener::from_std(listener)?;
        let url = format!("http://{}/", listener.local_addr()?);
        if json {
            println!("{}", serde_json::json!({ "url": url }));
        } else {
            println!("console on {url} (Ctrl-C to stop)");
        }
        tokio::spawn(encode_frames(snapshot_rx, frames_tx));
        // A small send buffer per page: a page that stops reading fills it
        // within about a second of frames, and its send then times out
        // (the kernel would otherwise queue megabytes for it).
        let listener = listener.tap_io(|tcp| {
            let _ = tcp.set_nodelay(true);
            let _ = socket2::SockRef::from(&*tcp).set_send_buffer_size(SEND_BUFFER);
        });
        let app = axum::Router::new()
            .route("/", get(page))
            .route("/ws", get(socket))
            .with_state(shared);
        axum::serve(listener, app)
            .with_graceful_shutdown(async move { done.notified().await })
            .await
            .context("serving the console")
    });
    server_gone.store(true, Ordering::SeqCst);
    let ran = pipeline
        .join()
        .map_err(|_| anyhow::anyhow!("the pipeline thread panicked"))?;
    served.and(ran)
}

/// Reads the token's first line from an owner-only file; refuses a short
/// one.
fn read_token(path: &std::path::Path) -> Result<String> {
    let text = phalanx::math::persist::read_private(path, 4096)
        .with_context(|| format!("reading the token file {}", path.display()))?;
    let token = text.lines().next().unwrap_or("").trim().to_string();
    if token.chars().count() < 16 || !token.bytes().all(|b| b.is_ascii_graphic()) {
        bail!(
            "the token in {} must be 16 printable characters at least, without spaces",
            path.display()
        );
    }
    Ok(token)
}

/// What ends the pipeline besides the source's end: the run's limit (and
/// Ctrl-C), or the server stopping.
struct Ends {
    limit: RunLimit,
    stop: Arc<AtomicBool>,
}

/// The pipeline: glove frames and requests in, commands to the board and
/// snapshots out, until the run's limit, Ctrl-C, the server's end or the
/// source's.
fn run_pipeline(
    mut console: Console,
    mut source: Box<dyn GloveSource + Send>,
    mut bridge: Option<ServoBridge<Box<dyn serialport::SerialPort>>>,
    requests: &mpsc::Receiver<(Request, Responder)>,
    snapshots: &watch::Sender<Snapshot>,
    ends: &Ends,
) -> Result<()> {
    let deadline = ends.limit.deadline()?;
    let mut frame = Frame::default();
    let mut last_tick = Instant::now();
    let mut last_screen = None;
    let mut rate = RateMeter::default();
    let mut costs = CostMeter::default();
    while !ends.limit.reached(console.frames(), deadline) && !ends.stop.load(Ordering::SeqCst) {
        let event = source.next_event(&mut frame)?;
        let started = Instant::now();
        let mut changed = false;
        match event {
            Event::Frame => {
                // A frame of another length cannot come from the source.
                console.glove_frame(&frame.values)?;
                rate.frame(started);
            }
            Event::Disconnected => {
                console.glove_lost();
                changed = true;
            }
            Event::End => break,
            _ => {
                if let Some(b) = bridge.as_mut() {
                    b.poll()?;
                }
                if started.duration_since(last_tick) < IDLE_TICK {
                    continue;
                }
            }
        }
        for _ in 0..REQUEST_QUEUE {
            let Ok((request, reply)) = requests.try_recv() else {
                break;
            };
            let answer = match console.handle(&request) {
                Ok(r) => serde_json::to_string(&r)?,
                Err(e) => error_json(&e.to_string()),
            };
            // A live page always has room (it holds at most MAX_IN_FLIGHT
            // requests here); one that went away needs no answer.
            let _ = reply.try_send(answer);
            changed = true;
        }
        console.tick(started.duration_since(last_tick).as_secs_f64());
        last_tick = started;
        if let Some(b) = bridge.as_mut() {
            b.send(console.pulses_us())?;
        }
        if event == Event::Frame {
            costs.record(started.elapsed());
        }
        let due = last_screen.is_none_or(|t| started.duration_since(t) >= SCREEN_PERIOD);
        if changed || due {
            last_screen = Some(started);
            snapshots.send_modify(|s| {
                s.update(&console);
                s.rate_hz = rate.hz();
                s.cost_us = costs.median_us();
            });
        }
    }
    Ok(())
}

/// Turns each new snapshot into JSON for the pages; ends when the
/// pipeline does, which ends every page's task.
async fn encode_frames(mut snapshots: watch::Receiver<Snapshot>, frames: watch::Sender<Arc<str>>) {
    while snapshots.changed().await.is_ok() {
        // Copied out, so the pipeline never waits on the encoding.
        let mut snapshot = snapshots.borrow_and_update().clone();
        snapshot.derive();
        match serde_json::to_string(&snapshot) {
            Ok(text) => {
                frames.send_replace(text.into());
            }
            Err(e) => {
                frames.send_replace(error_json(&e.to_string()).into());
            }
        }
    }
}

fn error_json(message: &str) -> String {
    serde_json::json!({ "type": "error", "message": message }).to_string()
}

/// Whether the request carries the token, when one is needed; compared in
/// constant time.
fn authorised(shared: &Shared, query: &HashMap<String, String>) -> bool {
    let Some(expected) = &shared.token else {
        return true;
    };
    let given = query.get("token").map_or("", String::as_str);
    let (a, b) = (expected.as_bytes(), given.as_bytes());
    let differ = a
        .iter()
        .zip(b)
        .fold(u8::from(a.len() != b.len()), |d, (x, y)| d | (x ^ y));
    differ == 0
}

/// A WebSocket opened by a page of another site would be a way for any
/// web page to move the hand: a browser's `Origin` must be this server.
fn same_origin(headers: &HeaderMap) -> bool {
    let Some(origin) = headers.get(header::ORIGIN) else {
        // Not a browser: the token, if any, decides.
        return true;
    };
    let host = headers.get(header::HOST).and_then(|h| h.to_str().ok());
    match (origin.to_str().ok(), host) {
        (Some(origin), Some(host)) => origin == format!("http://{host}"),
        _ => false,
    }
}

async fn page(
    State(shared): State<Arc<Shared>>,
    Query(query): Query<HashMap<String, String>>,
) -> Response {
    if !authorised(&shared, &query) {
        return (StatusCode::UNAUTHORIZED, "give the console's ?token=").into_response();
    }
    let mut response = shared.page.clone().into_response();
    let headers = response.headers_mut();
    headers.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("text/html; charset=utf-8"),
    );
    headers.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(
            "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; \
             connect-src 'self'; img-src data:; frame-ancestors 'none'",
        ),
    );
    response
}

async fn socket(
    State(shared): State<Arc<Shared>>,
    Query(query): Query<HashMap<String, String>>,
    headers: HeaderMap,
    upgrade: WebSocketUpgrade,
) -> Response {
    if !authorised(&shared, &query) {
        return (StatusCode::UNAUTHORIZED, "give the console's ?token=").into_response();
    }
    if !same_origin(&headers) {
        return (StatusCode::FORBIDDEN, "a page of another origin").into_response();
    }
    let Some(slot) = Slot::take(&shared) else {
        return (StatusCode::SERVICE_UNAVAILABLE, "too many pages open").into_response();
    };
    // Messages up to this size are read, and those over MAX_MESSAGE_BYTES
    // refused with an error the page shows; larger frames end the socket.
    upgrade
        .max_message_size(MAX_FRAME_BYTES)
        .max_frame_size(MAX_FRAME_BYTES)
        .on_upgrade(move |ws| async move {
            serve_page(ws, &slot.0).await;
        })
}

/// One of the [`MAX_CLIENTS`] places, given back when dropped (also when
/// an upgrade fails and its task never runs).
struct Slot(Arc<Shared>);

impl Slot {
    fn take(shared: &Arc<Shared>) -> Option<Self> {
        let taken = shared.clients.fetch_add(1, Ordering::SeqCst);
        let slot = Self(Arc::clone(shared));
        (taken < MAX_CLIENTS).then_some(slot)
    }
}

impl Drop for Slot {
    fn drop(&mut self) {
        self.0.clients.fetch_sub(1, Ordering::SeqCst);
    }
}

/// One page: the hello, then frames, answers and requests until either
/// side stops.
async fn serve_page(mut ws: WebSocket, shared: &Shared) {
    let mut frames = shared.frames.clone();
    let (reply_tx, mut replies) = tokio::sync::mpsc::channel::<String>(MAX_IN_FLIGHT);
    // Requests sent to the pipeline and not yet answered.
    let mut in_flight = 0usize;
    let mut hello = shared.hello.clone();
    hello.profiles = shared.store.list();
    let Ok(hello) = serde_json::to_string(&hello) else {
        return;
    };
    if send(&mut ws, hello).await.is_err() {
        return;
    }
    let mut window = (Instant::now(), 0u32);
    loop {
        tokio::select! {
            changed = frames.changed() => {
                if changed.is_err() {
                    break;
                }
                let text = frames.borrow_and_update().to_string();
                if send(&mut ws, text).await.is_err() {
                    break;
                }
            }
            Some(reply) = replies.recv() => {
                in_flight = in_flight.saturating_sub(1);
                if send(&mut ws, reply).await.is_err() {
                    break;
                }
            }
            message = ws.recv() => {
                let text = match message {
                    Some(Ok(Message::Text(t))) => t,
                    Some(Ok(Message::Binary(_))) => {
                        let _ = send(&mut ws, error_json("messages are JSON text")).await;
                        continue;
                    }
                    Some(Ok(Message::Ping(_) | Message::Pong(_))) => continue,
                    // Closed, or a frame over the size limit.
                    _ => break,
                };
                let now = Instant::now();
                if now.duration_since(window.0) >= Duration::from_secs(1) {
                    window = (now, 0);
                }
                window.1 += 1;
                // Every request gets one answer: the pipeline's result or
                // error, or one of these refusals.
                let refusal = if window.1 > MAX_REQUESTS_PER_S {
                    Some(format!("more than {MAX_REQUESTS_PER_S} requests a second; this one was dropped"))
                } else if in_flight >= MAX_IN_FLIGHT {
                    Some(format!(
                        "{MAX_IN_FLIGHT} requests are still unanswered; this one was dropped"
                    ))
                } else {
                    match Request::parse(text.as_str()) {
                        Ok(request) => match shared.requests.try_send((request, reply_tx.clone())) {
                            Ok(()) => {
                                in_flight += 1;
                                None
                            }
                            Err(_) => Some("the console is busy; this one was dropped".to_string()),
                        },
                        Err(e) => Some(e.to_string()),
                    }
                };
                if let Some(r) = refusal && send(&mut ws, error_json(&r)).await.is_err() {
                    break;
                }
            }
        }
    }
}

async fn send(ws: &mut WebSocket, text: String) -> Result<(), ()> {
    match tokio::time::timeout(SEND_TIMEOUT, ws.send(Message::Text(text.into()))).await {
        Ok(Ok(())) => Ok(()),
        _ => Err(()),
    }
}

/// Glove frames per second over the last second.
#[derive(Debug, Default)]
struct RateMeter {
    window: Option<Instant>,
    count: u32,
    hz: f64,
}

impl RateMeter {
    fn frame(&mut self, now: Instant) {
        let Some(start) = self.window else {
            self.window = Some(now);
            return;
        };
        // Intervals since the window's first frame.
        self.count += 1;
        let span = now.duration_since(start);
        if span >= Duration::from_secs(1) {
            self.hz = f64::from(self.count) / span.as_secs_f64();
            self.window = Some(now);
            self.count = 0;
        }
    }

    fn hz(&self) -> f64 {
        self.hz
    }
}

/// The median of the last 64 per-frame costs.
#[derive(Debug, Default)]
struct CostMeter {
    costs: Vec<f64>,
    next: usize,
}

impl CostMeter {
    const LEN: usize = 64;

    fn record(&mut self, cost: Duration) {
        let us = cost.as_secs_f64() * 1e6;
        if self.costs.len() < Self::LEN {
            self.costs.push(us);
        } else {
            self.costs[self.next] = us;
        }
        self.next = (self.next + 1) % Self::LEN;
    }

    fn median_us(&self) -> f64 {
        let mut sorted = self.costs.clone();
        sorted.sort_by(f64::total_cmp);
        sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_this_servers_pages_may_open_a_socket() {
        let mut h = HeaderMap::new();
        assert!(same_origin(&h));
        h.insert(header::HOST, HeaderValue::from_static("127.0.0.1:8080"));
        h.insert(
            header::ORIGIN,
            HeaderValue::from_static("http://127.0.0.1:8080"),
        );
        assert!(same_origin(&h));
        h.insert(
            header::ORIGIN,
            HeaderValue::from_static("http://evil.example"),
        );
        assert!(!same_origin(&h));
        h.insert(header::ORIGIN, HeaderValue::from_static("null"));
        assert!(!same_origin(&h));
    }

    #[test]
    fn cost_medians_and_rates() {
        let mut c = CostMeter::default();
        assert!(c.median_us().is_nan());
        for us in [5, 1, 3, 100, 2] {
            c.record(Duration::from_micros(us));
        }
        assert!((c.median_us() - 3.0).abs() < 1e-9);
        let mut r = RateMeter::default();
        let t0 = Instant::now();
        for k in 0..=50 {
            r.frame(t0 + Duration::from_millis(20 * k));
        }
        assert!((r.hz() - 50.0).abs() < 1e-9, "{}", r.hz());
    }
}
