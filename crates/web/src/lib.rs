//! glidepath-web: the operator view.
//!
//! A [`WebSink`] takes the monitor's [`FrameRecord`]s (and, when there is one,
//! the camera frame) and serves them live to a browser, on its own thread with
//! its own tokio runtime:
//!
//! | path | what |
//! |---|---|
//! | `/` | the operator page: annotated frame, decision banner, counter, source, confidence, distance, height, strip chart, event log (one self-contained HTML file, no external resources) |
//! | `/api/state` | JSON: counts, `source` (the scenario or source being run, or null), `ended` (true once the run has ended), the latest record and the last [`WebConfig::history`] records |
//! | `/api/records` | Server-Sent Events: every record as an `event: record` with the JSON of [`record_value`]; `event: lagged` with `{"skipped": n}` when this client fell behind; `event: source` with `{"source": name}` when the source is named ([`WebSink::set_source`]); `event: ended` with `{"ended": true}` when the run ends ([`WebSink::end`]) |
//! | `/api/frame.jpg` | the latest frame, annotated, as JPEG (404 before the first frame) |
//! | `/api/stream.mjpg` | the frames as `multipart/x-mixed-replace` MJPEG |
//!
//! Frames are encoded at most [`WebConfig::max_fps`] times a second over all clients.
//!
//! [`WebSink::publish`] never waits for a client: records go into a bounded
//! broadcast channel (a client that falls more than
//! [`WebConfig::channel_capacity`] records behind skips the oldest and is told
//! how many), and only the newest frame is kept (copied, not encoded: JPEG
//! encoding and drawing the overlay happen on the server's threads, only
//! when a client asks for a frame). The locks `publish` takes are held by the
//! server only to copy a few pointers.

use std::collections::VecDeque;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;

use glidepath_monitor::FrameRecord;
use image::RgbImage;
use serde_json::Value;
use tokio::sync::{broadcast, oneshot, watch};

mod record;
mod server;

pub use record::{decision_word, overlay_for, parse_decision, record_value, shown_decision};

/// The address the operator view listens on unless told otherwise.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8787";

/// Errors starting the operator view.
#[derive(Debug, thiserror::Error)]
pub enum WebError {
    /// The address could not be resolved or bound.
    #[error("web: cannot listen on {addr}: {error}")]
    Bind {
        /// The address as given.
        addr: String,
        /// Why.
        error: std::io::Error,
    },
    /// The server's runtime or thread could not be started.
    #[error("web: cannot start the server thread: {0}")]
    Runtime(std::io::Error),
}

/// Settings of the operator view.
#[derive(Debug, Clone, PartialEq)]
pub struct WebConfig {
    /// Listen address, `host:port` (port 0 picks a free port; see [`WebSink::addr`]).
    pub addr: String,
    /// Records kept for `/api/state` (and so for a page that opens mid-flight).
    pub history: usize,
    /// Records a streaming client may fall behind before it skips the oldest.
    pub channel_capacity: usize,
    /// Frames encoded per second at most, over all clients (`/api/frame.jpg`
    /// and `/api/stream.mjpg` share them): the CPU the view may take from the monitor.
    pub max_fps: f64,
    /// JPEG quality, 1–100.
    pub jpeg_quality: u8,
    /// Draw the monitor's overlay (box, polygon, points, banner) on the frames.
    pub annotate: bool,
}

impl Default for WebConfig {
    fn default() -> Self {
        WebConfig {
            addr: DEFAULT_ADDR.to_string(),
            history: 600,
            channel_capacity: 256,
            max_fps: 5.0,
            jpeg_quality: 80,
            annotate: true,
        }
    }
}

impl WebConfig {
    /// The default settings on another address.
    pub fn at(addr: &str) -> Self {
        WebConfig {
            addr: addr.to_string(),
            ..WebConfig::default()
        }
    }
}

/// Counters of a running operator view.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct WebStats {
    /// Records published.
    pub published: u64,
    /// Records published with a frame.
    pub images: u64,
    /// Frames encoded to JPEG (at most one per frame; none without a client asking).
    pub frames_encoded: u64,
    /// Records that streaming clients skipped because they fell behind (summed over clients).
    pub records_skipped: u64,
    /// Clients on `/api/records` now.
    pub sse_clients: usize,
    /// Clients on `/api/stream.mjpg` now.
    pub mjpeg_clients: usize,
}

/// The newest frame, as published (not yet encoded).
pub(crate) struct RawFrame {
    pub(crate) seq: u64,
    pub(crate) frame: u64,
    pub(crate) record: FrameRecord,
    pub(crate) extra: Option<Value>,
    pub(crate) image: RgbImage,
}

/// An encoded frame.
pub(crate) struct Jpeg {
    pub(crate) seq: u64,
    pub(crate) frame: u64,
    pub(crate) bytes: axum::body::Bytes,
}

/// What the publisher and the server share.
pub(crate) struct Shared {
    pub(crate) cfg: WebConfig,
    /// When this server started, Unix ms: tells a page that sequence numbers restarted.
    pub(crate) instance: u64,
    /// Server-Sent Events: the event's name and its JSON text.
    pub(crate) records: broadcast::Sender<(&'static str, Arc<str>)>,
    /// The scenario or source being run, as the page names it.
    pub(crate) source: Mutex<Option<String>>,
    /// Whether the run has ended (no more records will come).
    pub(crate) ended: AtomicBool,
    pub(crate) recent: Mutex<VecDeque<Arc<Value>>>,
    pub(crate) latest_frame: Mutex<Option<Arc<RawFrame>>>,
    /// Sequence number of the newest frame (0: none yet).
    pub(crate) frame_seq: watch::Sender<u64>,
    pub(crate) jpeg: Mutex<Option<Arc<Jpeg>>>,
    pub(crate) encoding: Mutex<()>,
    /// When the last frame was encoded: frames are encoded at most `max_fps` times a second.
    pub(crate) last_encode: Mutex<Option<std::time::Instant>>,
    pub(crate) published: AtomicU64,
    pub(crate) images: AtomicU64,
    pub(crate) encoded: AtomicU64,
    pub(crate) skipped: AtomicU64,
    pub(crate) sse_clients: AtomicUsize,
    pub(crate) mjpeg_clients: AtomicUsize,
}

/// A poisoned lock only means another thread panicked while holding it; the
/// data (pointers and counters) is still usable.
pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Shared {
    pub(crate) fn stats(&self) -> WebStats {
        WebStats {
            published: self.published.load(Ordering::Relaxed),
            images: self.images.load(Ordering::Relaxed),
            frames_encoded: self.encoded.load(Ordering::Relaxed),
            records_skipped: self.skipped.load(Ordering::Relaxed),
            sse_clients: self.sse_clients.load(Ordering::Relaxed),
            mjpeg_clients: self.mjpeg_clients.load(Ordering::Relaxed),
        }
    }
}

/// The operator view: a web server on its own thread, fed by [`WebSink::publish`].
///
/// Dropping it stops the server.
pub struct WebSink {
    shared: Arc<Shared>,
    addr: SocketAddr,
    stop: Option<oneshot::Sender<()>>,
    thread: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for WebSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WebSink")
            .field("addr", &self.addr)
            .field("stats", &self.stats())
            .finish()
    }
}

impl WebSink {
    /// Binds `cfg.addr` (an error names the address) and starts serving on a
    /// new thread.
    pub fn start(cfg: WebConfig) -> Result<WebSink, WebError> {
        let bind_err = |error| WebError::Bind {
            addr: cfg.addr.clone(),
            error,
        };
        let listener = std::net::TcpListener::bind(cfg.addr.as_str()).map_err(bind_err)?;
        listener.set_nonblocking(true).map_err(bind_err)?;
        let addr = listener.local_addr().map_err(bind_err)?;
        let (records, _) = broadcast::channel(cfg.channel_capacity.max(1));
        let (frame_seq, _) = watch::channel(0u64);
        let instance = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_millis() as u64);
        let shared = Arc::new(Shared {
            cfg,
            instance,
            records,
            source: Mutex::new(None),
            ended: AtomicBool::new(false),
            recent: Mutex::new(VecDeque::new()),
            latest_frame: Mutex::new(None),
            frame_seq,
            jpeg: Mutex::new(None),
            encoding: Mutex::new(()),
            last_encode: Mutex::new(None),
            published: AtomicU64::new(0),
            images: AtomicU64::new(0),
            encoded: AtomicU64::new(0),
            skipped: AtomicU64::new(0),
            sse_clients: AtomicUsize::new(0),
            mjpeg_clients: AtomicUsize::new(0),
        });
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .thread_name("glidepath-web")
            .build()
            .map_err(WebError::Runtime)?;
        let (stop, stopped) = oneshot::channel::<()>();
        let app = server::router(Arc::clone(&shared));
        let thread = std::thread::Builder::new()
            .name("glidepath-web".into())
            .spawn(move || server::run(runtime, listener, app, stopped))
            .map_err(WebError::Runtime)?;
        Ok(WebSink {
            shared,
            addr,
            stop: Some(stop),
            thread: Some(thread),
        })
    }

    /// The address actually bound (the real port when 0 was asked for).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// `http://ADDR/`, the page's address.
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// Publishes one record and, if given, its frame (unannotated: the view
    /// draws the overlay itself). Never waits for a client.
    pub fn publish(&self, rec: &FrameRecord, image: Option<&RgbImage>) {
        self.publish_with(rec, image, None);
    }

    /// [`WebSink::publish`] with extra fields for the JSON (an object): its
    /// `"decision"` word, when present, is shown instead of the monitor's
    /// (e.g. the live loop's fail-safe decision), its `"reason"` is drawn on
    /// the frame, and its other fields are added to the record's JSON.
    pub fn publish_with(&self, rec: &FrameRecord, image: Option<&RgbImage>, extra: Option<&Value>) {
        let sh = &self.shared;
        let seq = sh.published.fetch_add(1, Ordering::Relaxed) + 1;
        let value = record_value(rec, seq, image.is_some(), extra);
        let text: Arc<str> = value.to_string().into();
        let evicted = {
            let mut recent = lock(&sh.recent);
            let evicted = if recent.len() >= sh.cfg.history.max(1) {
                recent.pop_front()
            } else {
                None
            };
            recent.push_back(Arc::new(value));
            evicted
        };
        drop(evicted);
        // No subscriber is not an error: nobody is watching.
        let _ = sh.records.send(("record", text));
        if let Some(im) = image {
            sh.images.fetch_add(1, Ordering::Relaxed);
            let raw = Arc::new(RawFrame {
                seq,
                frame: rec.frame,
                record: rec.clone(),
                extra: extra.cloned(),
                image: im.clone(),
            });
            let old = lock(&sh.latest_frame).replace(raw);
            drop(old);
            sh.frame_seq.send_replace(seq);
        }
    }

    /// Names the scenario or source being run (a directory, a video, a
    /// stream), shown by the page; an open page is told at once.
    pub fn set_source(&self, name: &str) {
        *lock(&self.shared.source) = Some(name.to_string());
        let text = serde_json::json!({ "source": name }).to_string();
        let _ = self.shared.records.send(("source", text.into()));
    }

    /// Marks the run as ended: `/api/state` says `"ended": true` and open
    /// pages get an `ended` event (the page then shows "ended", not "live").
    /// Records published later still show, but the flag stays.
    pub fn end(&self) {
        self.shared.ended.store(true, Ordering::Relaxed);
        let _ = self
            .shared
            .records
            .send(("ended", Arc::from("{\"ended\":true}")));
    }

    /// Whether [`WebSink::end`] was called.
    pub fn ended(&self) -> bool {
        self.shared.ended.load(Ordering::Relaxed)
    }

    /// The counters.
    pub fn stats(&self) -> WebStats {
        self.shared.stats()
    }

    /// Blocks while the server runs (it runs until the process ends), for a
    /// command that keeps showing its final state after its work is done.
    pub fn join(mut self) {
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for WebSink {
    fn drop(&mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
