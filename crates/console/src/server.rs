//! The console served to browsers (feature `server`): a pipeline thread
//! runs the glove, the [`Console`] and the servo board; a small web server
//! (axum) serves [`crate::PAGE`] and one WebSocket per page.
//!
//! The pipeline never waits for a page: it copies its state into a watch
//! channel at the screen's rate, a task turns the latest copy into JSON,
//! and each page's task sends the newest text it has (a slow page skips
//! frames; one that stops reading is dropped after 2 s).
//! Requests reach the pipeline through a bounded queue, already parsed
//! and checked. `phalanx serve` is this module behind a command line.

use crate::error::{Error, Result};
use crate::{Console, Hello, ProfileStore, Request, RobotHand, Snapshot};
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Query, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::serve::ListenerExt as _;
use phalanx_io::serialport::SerialPort;
use phalanx_io::{Event, Frame, GloveSource, ServoBridge};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, mpsc};
use std::time::{Duration, Instant};
use tokio::sync::{Notify, watch};

/// A console ready to serve: the state, where its frames come from, the
/// board it drives, and who may connect.
pub struct Served {
    /// The console, with its profile store if pages may save profiles.
    pub console: Console,
    /// The page's title (the profile's name).
    pub title: String,
    /// The glove (or a replay, or a simulated glove).
    pub source: Box<dyn GloveSource + Send>,
    /// The servo board, if one is driven.
    pub bridge: Option<ServoBridge<Box<dyn SerialPort>>>,
    /// The token pages must give as `?token=` (see [`read_token`]); none
    /// only on loopback.
    pub token: Option<String>,
    /// A URDF robot hand to draw from the commands, retargeted.
    pub robot: Option<RobotHand>,
}

impl std::fmt::Debug for Served {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Served")
            .field("title", &self.title)
            .field("bridge", &self.bridge.is_some())
            .field("token", &self.token.as_ref().map(|_| "…"))
            .field("robot", &self.robot.as_ref().map(|r| r.view().name))
            .finish_non_exhaustive()
    }
}

impl Served {
    /// Serves on `listener` until the source ends, `stop` (asked with the
    /// frames so far, every loop) says so, or the server fails;
    /// `on_listening` is told the page's URL once the server is up.
    ///
    /// # Errors
    ///
    /// [`Error::Refused`] for a listener beyond loopback without a token
    /// (anyone who reaches the port could move the hand);
    /// [`Error::Server`] when the socket or the runtime fails; the
    /// source's, the console's or the board's error that ended the
    /// pipeline.
    pub fn run(
        self,
        listener: std::net::TcpListener,
        stop: impl Fn(u64) -> bool + Send + 'static,
        on_listening: impl FnOnce(&str),
    ) -> Result<()> {
        let server = |context: &'static str| move |error| Error::Server { context, error };
        let address = listener
            .local_addr()
            .map_err(server("reading the listening address"))?;
        if !address.ip().is_loopback() && self.token.is_none() {
            return Err(Error::Refused(format!(
                "serving on {address} beyond this machine needs a token"
            )));
        }
        listener
            .set_nonblocking(true)
            .map_err(server("setting the listener non-blocking"))?;
        let Self {
            console,
            title,
            source,
            bridge,
            token,
            robot,
        } = self;
        let mut hello = Hello::new(&console, &title);
        hello.robot = robot.as_ref().map(RobotHand::view);
        let store = console.store().cloned();
        let (snapshot_tx, snapshot_rx) = watch::channel(Snapshot::default());
        let (frames_tx, frames_rx) = watch::channel(Arc::<str>::from(""));
        let (request_tx, request_rx) = mpsc::sync_channel(REQUEST_QUEUE);
        // The pipeline's end stops the server, and the server's the pipeline.
        let done = Arc::new(Notify::new());
        let server_gone = Arc::new(AtomicBool::new(false));
        let (pipeline_done, gone) = (Arc::clone(&done), Arc::clone(&server_gone));
        let pipeline = std::thread::Builder::new()
            .name("pipeline".into())
            .spawn(move || {
                let ends = Ends {
                    stop: Box::new(stop),
                    server_gone: gone,
                };
                let result =
                    run_pipeline(console, source, bridge, &request_rx, &snapshot_tx, &ends);
                pipeline_done.notify_one();
                result
            })
            .map_err(server("starting the pipeline thread"))?;
        let shared = Arc::new(Shared {
            page: crate::PAGE.to_string(),
            hello,
            store,
            token,
            frames: frames_rx,
            requests: request_tx,
            clients: AtomicUsize::new(0),
        });
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(server("starting the async runtime"))?;
        let served = runtime.block_on(async {
            let listener = tokio::net::TcpListener::from_std(listener)
                .map_err(server("handing the listener to the runtime"))?;
            on_listening(&format!("http://{address}/"));
            tokio::spawn(encode_frames(snapshot_rx, frames_tx, robot));
            // A small send buffer per page: a page that stops reading fills
            // it within about a second of frames, and its send then times
            // out (the kernel would otherwise queue megabytes for it).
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
                .map_err(server("serving the console"))
        });
        server_gone.store(true, Ordering::SeqCst);
        let ran = pipeline
            .join()
            .map_err(|_| Error::Refused("the pipeline thread panicked".into()))?;
        served.and(ran)
    }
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
    store: Option<ProfileStore>,
    token: Option<String>,
    frames: watch::Receiver<Arc<str>>,
    requests: mpsc::SyncSender<(Request, Responder)>,
    clients: AtomicUsize,
}

/// The token of a token file: its first line, from a file only its owner
/// may read (4 KiB at most).
///
/// # Errors
///
/// [`Error::Server`] when the file cannot be read or others may read
/// it; [`Error::Refused`] for a token shorter than 16 printable
/// characters or one with spaces.
pub fn read_token(path: &std::path::Path) -> Result<String> {
    let text = phalanx_math::persist::read_private(path, 4096).map_err(|error| Error::Server {
        context: "reading the token file",
        error,
    })?;
    let token = text.lines().next().unwrap_or("").trim().to_string();
    if token.chars().count() < 16 || !token.bytes().all(|b| b.is_ascii_graphic()) {
        return Err(Error::Refused(format!(
            "the token in {} must be 16 printable characters at least, without spaces",
            path.display()
        )));
    }
    Ok(token)
}

/// What ends the pipeline besides the source's end: the caller's `stop`,
/// or the server stopping.
struct Ends {
    stop: Box<dyn Fn(u64) -> bool + Send>,
    server_gone: Arc<AtomicBool>,
}

/// The pipeline: glove frames and requests in, commands to the board and
/// snapshots out, until the caller's stop, the server's end or the
/// source's.
fn run_pipeline(
    mut console: Console,
    mut source: Box<dyn GloveSource + Send>,
    mut bridge: Option<ServoBridge<Box<dyn SerialPort>>>,
    requests: &mpsc::Receiver<(Request, Responder)>,
    snapshots: &watch::Sender<Snapshot>,
    ends: &Ends,
) -> Result<()> {
    let mut frame = Frame::default();
    let mut last_tick = Instant::now();
    let mut last_screen = None;
    let mut rate = RateMeter::default();
    let mut costs = CostMeter::default();
    while !(ends.stop)(console.frames()) && !ends.server_gone.load(Ordering::SeqCst) {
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
                Ok(r) => serde_json::to_string(&r).unwrap_or_else(|e| error_json(&e.to_string())),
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
async fn encode_frames(
    mut snapshots: watch::Receiver<Snapshot>,
    frames: watch::Sender<Arc<str>>,
    mut robot: Option<RobotHand>,
) {
    let mut links = Vec::new();
    while snapshots.changed().await.is_ok() {
        // Copied out, so the pipeline never waits on the encoding.
        let mut snapshot = snapshots.borrow_and_update().clone();
        snapshot.derive();
        if let Some(r) = robot.as_mut() {
            // The robot follows the commanded hand (tens of µs a frame).
            if let Err(e) = r.fill(&snapshot.values, &mut links) {
                frames.send_replace(error_json(&format!("robot hand: {e}")).into());
                continue;
            }
            snapshot.robot.clone_from(&links);
        }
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
    hello.profiles = shared
        .store
        .as_ref()
        .map(ProfileStore::list)
        .unwrap_or_default();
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

    fn served(token: Option<String>) -> Served {
        use phalanx_io::sim::{SimulatedGlove, SimulatedSource};
        use phalanx_io::{LivePipeline, Profile};
        let profile = Profile::load("inmoov").unwrap();
        let mapping = profile.mapping(None).unwrap();
        let pipeline = LivePipeline::new(profile.glove.format().unwrap(), mapping.clone()).unwrap();
        let glove = SimulatedGlove::new(&profile, Some(&mapping), 2.0).unwrap();
        Served {
            console: Console::new(pipeline, Vec::new(), crate::Settings::default()).unwrap(),
            title: profile.name,
            source: Box::new(SimulatedSource::new(glove, 50.0).unwrap()),
            bridge: None,
            token,
            robot: None,
        }
    }

    #[test]
    fn beyond_loopback_needs_a_token() {
        let listener = std::net::TcpListener::bind("0.0.0.0:0").unwrap();
        let e = served(None).run(listener, |_| true, |_| {}).unwrap_err();
        assert!(matches!(e, Error::Refused(_)), "{e}");
        // On loopback it serves, until `stop` ends it (at once here).
        let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let mut url = String::new();
        served(None)
            .run(listener, |_| true, |u| url = u.to_string())
            .unwrap();
        assert!(url.starts_with("http://127.0.0.1:"), "{url}");
    }

    #[test]
    fn short_or_open_tokens_are_refused() {
        let dir = std::env::temp_dir().join(format!("phalanx-token-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let write = |name: &str, text: &str, mode: u32| {
            let path = dir.join(name);
            std::fs::write(&path, text).unwrap();
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                std::fs::set_permissions(&path, std::fs::Permissions::from_mode(mode)).unwrap();
            }
            #[cfg(not(unix))]
            let _ = mode;
            path
        };
        let good = write("good", "0123456789abcdef-token\nignored\n", 0o600);
        assert_eq!(read_token(&good).unwrap(), "0123456789abcdef-token");
        let short = write("short", "tooshort\n", 0o600);
        assert!(matches!(read_token(&short), Err(Error::Refused(_))));
        let spaced = write("spaced", "0123456789 abcdef\n", 0o600);
        assert!(matches!(read_token(&spaced), Err(Error::Refused(_))));
        #[cfg(unix)]
        {
            let open = write("open", "0123456789abcdef-token\n", 0o644);
            assert!(matches!(read_token(&open), Err(Error::Server { .. })));
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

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
