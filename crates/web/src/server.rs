//! The HTTP side: the page, the JSON state, the record stream and the frames.

use std::convert::Infallible;
use std::future::IntoFuture;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

use axum::body::{Body, Bytes};
use axum::extract::State;
use axum::http::{header, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use futures_util::Stream;
use glidepath_video::annotate::draw_overlay;
use image::codecs::jpeg::JpegEncoder;
use tokio::sync::{broadcast, oneshot};

use crate::{lock, overlay_for, Jpeg, Shared};

/// The operator page, one self-contained file.
pub(crate) const PAGE: &str = include_str!("page.html");

/// The multipart boundary of `/api/stream.mjpg`.
const BOUNDARY: &str = "glidepathframe";

pub(crate) fn router(shared: Arc<Shared>) -> Router {
    Router::new()
        .route("/", get(page))
        .route("/index.html", get(page))
        .route("/api/state", get(state))
        .route("/api/records", get(records))
        .route("/api/frame.jpg", get(frame_jpg))
        .route("/api/stream.mjpg", get(mjpeg))
        .with_state(shared)
}

/// The server thread: serves until `stopped` fires (or its sender is dropped).
pub(crate) fn run(
    runtime: tokio::runtime::Runtime,
    listener: std::net::TcpListener,
    app: Router,
    stopped: oneshot::Receiver<()>,
) {
    runtime.block_on(async move {
        let Ok(listener) = tokio::net::TcpListener::from_std(listener) else {
            return;
        };
        tokio::select! {
            _ = axum::serve(listener, app).into_future() => {}
            _ = stopped => {}
        }
    });
    // Open streams end with the runtime.
    runtime.shutdown_timeout(Duration::from_millis(200));
}

async fn page() -> Response {
    ([(header::CACHE_CONTROL, "no-store")], Html(PAGE)).into_response()
}

async fn state(State(sh): State<Arc<Shared>>) -> Response {
    // Copy the pointers under the lock, serialise outside it.
    let recent: Vec<_> = lock(&sh.recent).iter().cloned().collect();
    let frame = lock(&sh.latest_frame)
        .as_ref()
        .map(|f| serde_json::json!({"seq": f.seq, "frame": f.frame}));
    let recent: Vec<&serde_json::Value> = recent.iter().map(|v| &**v).collect();
    let body = serde_json::json!({
        "service": "glidepath-web",
        "version": env!("CARGO_PKG_VERSION"),
        "instance": sh.instance,
        "stats": sh.stats(),
        "history": sh.cfg.history,
        "source": lock(&sh.source).clone(),
        "ended": sh.ended.load(Ordering::Relaxed),
        "latest": recent.last(),
        "frame": frame,
        "recent": recent,
    });
    (
        [
            (header::CONTENT_TYPE, "application/json"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        body.to_string(),
    )
        .into_response()
}

/// Counts a client while it is connected.
struct ClientGuard {
    shared: Arc<Shared>,
    mjpeg: bool,
}

impl ClientGuard {
    fn new(shared: &Arc<Shared>, mjpeg: bool) -> Self {
        Self::counter(shared, mjpeg).fetch_add(1, Ordering::Relaxed);
        ClientGuard {
            shared: Arc::clone(shared),
            mjpeg,
        }
    }

    fn counter(shared: &Shared, mjpeg: bool) -> &AtomicUsize {
        if mjpeg {
            &shared.mjpeg_clients
        } else {
            &shared.sse_clients
        }
    }
}

impl Drop for ClientGuard {
    fn drop(&mut self) {
        Self::counter(&self.shared, self.mjpeg).fetch_sub(1, Ordering::Relaxed);
    }
}

async fn records(
    State(sh): State<Arc<Shared>>,
) -> Sse<impl Stream<Item = Result<Event, Infallible>>> {
    let rx = sh.records.subscribe();
    let guard = ClientGuard::new(&sh, false);
    let stream = futures_util::stream::unfold((rx, guard), |(mut rx, guard)| async move {
        let event = match rx.recv().await {
            Ok((kind, text)) => Event::default().event(kind).data(&*text),
            Err(broadcast::error::RecvError::Lagged(n)) => {
                guard.shared.skipped.fetch_add(n, Ordering::Relaxed);
                Event::default()
                    .event("lagged")
                    .data(format!("{{\"skipped\":{n}}}"))
            }
            Err(broadcast::error::RecvError::Closed) => return None,
        };
        Some((Ok(event), (rx, guard)))
    });
    Sse::new(stream).keep_alive(KeepAlive::default())
}

/// The newest frame as JPEG, encoding it if the cached one is older. Blocking.
pub(crate) fn latest_jpeg(sh: &Shared) -> Option<Arc<Jpeg>> {
    let newest = lock(&sh.latest_frame).as_ref().map(|f| f.seq)?;
    if let Some(j) = lock(&sh.jpeg).as_ref().filter(|j| j.seq == newest) {
        return Some(Arc::clone(j));
    }
    // One encoder at a time; whoever waited may find the work done.
    let _busy = lock(&sh.encoding);
    let raw = lock(&sh.latest_frame).clone()?;
    if let Some(j) = lock(&sh.jpeg).as_ref().filter(|j| j.seq == raw.seq) {
        return Some(Arc::clone(j));
    }
    let mut buf = Vec::new();
    let encoded = if sh.cfg.annotate {
        let mut im = raw.image.clone();
        draw_overlay(&mut im, &overlay_for(&raw.record, raw.extra.as_ref()));
        JpegEncoder::new_with_quality(&mut buf, sh.cfg.jpeg_quality.clamp(1, 100)).encode_image(&im)
    } else {
        JpegEncoder::new_with_quality(&mut buf, sh.cfg.jpeg_quality.clamp(1, 100))
            .encode_image(&raw.image)
    };
    if encoded.is_err() {
        return None;
    }
    sh.encoded.fetch_add(1, Ordering::Relaxed);
    *lock(&sh.last_encode) = Some(std::time::Instant::now());
    let j = Arc::new(Jpeg {
        seq: raw.seq,
        frame: raw.frame,
        bytes: Bytes::from(buf),
    });
    *lock(&sh.jpeg) = Some(Arc::clone(&j));
    Some(j)
}

/// Seconds between two encodings at most `max_fps`.
fn min_gap(sh: &Shared) -> Duration {
    Duration::from_secs_f64(1.0 / sh.cfg.max_fps.clamp(0.1, 1000.0))
}

async fn encode_latest(sh: &Arc<Shared>) -> Option<Arc<Jpeg>> {
    // A newer frame than the one encoded waits until the rate allows it.
    let newest = lock(&sh.latest_frame).as_ref().map(|f| f.seq);
    let cached = lock(&sh.jpeg).as_ref().map(|j| j.seq);
    if newest.is_some() && newest != cached {
        let last = *lock(&sh.last_encode);
        if let Some(t) = last {
            tokio::time::sleep_until(tokio::time::Instant::from_std(t + min_gap(sh))).await;
        }
    }
    let sh = Arc::clone(sh);
    tokio::task::spawn_blocking(move || latest_jpeg(&sh))
        .await
        .ok()
        .flatten()
}

async fn frame_jpg(State(sh): State<Arc<Shared>>) -> Response {
    match encode_latest(&sh).await {
        Some(j) => (
            [
                (header::CONTENT_TYPE, "image/jpeg".to_string()),
                (header::CACHE_CONTROL, "no-store".to_string()),
                (
                    header::HeaderName::from_static("x-frame"),
                    j.frame.to_string(),
                ),
                (header::HeaderName::from_static("x-seq"), j.seq.to_string()),
            ],
            j.bytes.clone(),
        )
            .into_response(),
        None => (StatusCode::NOT_FOUND, "no frame yet\n").into_response(),
    }
}

async fn mjpeg(State(sh): State<Arc<Shared>>) -> Response {
    let rx = sh.frame_seq.subscribe();
    let guard = ClientGuard::new(&sh, true);
    // State: the seq sent last.
    let stream = futures_util::stream::unfold(
        (rx, guard, 0u64),
        |(mut rx, guard, mut last_seq)| async move {
            loop {
                // Wait for a frame newer than the last one sent.
                loop {
                    let cur = *rx.borrow_and_update();
                    if cur != 0 && cur != last_seq {
                        break;
                    }
                    if rx.changed().await.is_err() {
                        return None;
                    }
                }
                // Whatever is newest once the rate allows: frames in between are dropped.
                let Some(j) = encode_latest(&guard.shared).await else {
                    last_seq = *rx.borrow();
                    continue;
                };
                last_seq = j.seq;
                let head = format!(
                    "--{BOUNDARY}\r\nContent-Type: image/jpeg\r\nContent-Length: {}\r\nX-Frame: {}\r\n\r\n",
                    j.bytes.len(),
                    j.frame
                );
                let mut part = Vec::with_capacity(head.len() + j.bytes.len() + 2);
                part.extend_from_slice(head.as_bytes());
                part.extend_from_slice(&j.bytes);
                part.extend_from_slice(b"\r\n");
                return Some((
                    Ok::<_, Infallible>(Bytes::from(part)),
                    (rx, guard, last_seq),
                ));
            }
        },
    );
    (
        [
            (
                header::CONTENT_TYPE,
                format!("multipart/x-mixed-replace; boundary={BOUNDARY}"),
            ),
            (header::CACHE_CONTROL, "no-store".to_string()),
        ],
        Body::from_stream(stream),
    )
        .into_response()
}
