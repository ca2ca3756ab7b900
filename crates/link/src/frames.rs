//! Frames for live runs, delivered through a keep-latest slot.
//!
//! A producer thread (camera, video file at its real rate, image directory at
//! a given rate) puts each frame into a [`LatestSlot`] the moment it "arrives".
//! The monitor takes the newest frame when it is ready. **Drop policy: keep
//! latest** — if a frame is still waiting when the next one arrives, the
//! waiting one is dropped and counted; the monitor never works on an old frame
//! while a newer one exists. With [`Pace::Replay`] nothing is dropped: the
//! producer waits until the monitor took the previous frame (offline replays).

use std::path::{Path, PathBuf};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use image::RgbImage;

use crate::conn::Clock;
use crate::LinkError;

/// One frame as it arrived.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Index in the source, from 0 (gaps mean dropped or failed frames upstream).
    pub index: u64,
    /// Arrival time on the live clock, seconds (the latency reference).
    pub time_s: f64,
    /// Time in the source (container timestamp, or index / fps), seconds.
    pub source_time_s: f64,
    /// The image, or `None` when it failed to decode.
    pub image: Option<RgbImage>,
    /// What went wrong when `image` is `None`.
    pub note: Option<String>,
}

/// How the producer paces frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pace {
    /// Frames arrive at their source times; late processing drops frames (keep latest).
    RealTime,
    /// As fast as the monitor takes them, none dropped (replays).
    Replay,
}

#[derive(Debug, Default)]
struct SlotInner {
    frame: Option<Frame>,
    dropped: u64,
    delivered: u64,
    closed: bool,
    end_note: Option<String>,
}

/// The keep-latest hand-over between a producer and the monitor.
#[derive(Debug, Default)]
pub struct LatestSlot {
    inner: Mutex<SlotInner>,
    cv: Condvar,
}

/// What [`LatestSlot::take`] got.
#[derive(Debug)]
pub enum Take {
    /// The newest frame.
    Frame(Frame),
    /// Nothing within the timeout.
    Timeout,
    /// The source ended (with a note when it ended on an error).
    Closed(Option<String>),
}

impl LatestSlot {
    /// An empty slot.
    pub fn new() -> Arc<Self> {
        Arc::new(Self::default())
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, SlotInner> {
        // A poisoned lock only means a producer panicked; the data is still usable.
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Puts a frame; a frame still waiting is dropped (counted).
    pub fn put(&self, frame: Frame) {
        let mut g = self.lock();
        if g.frame.replace(frame).is_some() {
            g.dropped += 1;
        }
        self.cv.notify_all();
    }

    /// Puts a frame after waiting (at most `timeout`) for the slot to be empty.
    pub fn put_waiting(&self, frame: Frame, timeout: Duration) {
        let deadline = Instant::now() + timeout;
        let mut g = self.lock();
        while g.frame.is_some() && !g.closed {
            let now = Instant::now();
            if now >= deadline {
                break;
            }
            g = match self.cv.wait_timeout(g, deadline - now) {
                Ok((g, _)) => g,
                Err(p) => p.into_inner().0,
            };
        }
        if g.frame.replace(frame).is_some() {
            g.dropped += 1;
        }
        self.cv.notify_all();
    }

    /// Marks the end of the source.
    pub fn close(&self, note: Option<String>) {
        let mut g = self.lock();
        g.closed = true;
        g.end_note = note;
        self.cv.notify_all();
    }

    /// Takes the newest frame, waiting up to `timeout`.
    pub fn take(&self, timeout: Duration) -> Take {
        let deadline = Instant::now() + timeout;
        let mut g = self.lock();
        loop {
            if let Some(f) = g.frame.take() {
                g.delivered += 1;
                self.cv.notify_all();
                return Take::Frame(f);
            }
            if g.closed {
                return Take::Closed(g.end_note.clone());
            }
            let now = Instant::now();
            if now >= deadline {
                return Take::Timeout;
            }
            g = match self.cv.wait_timeout(g, deadline - now) {
                Ok((g, _)) => g,
                Err(p) => p.into_inner().0,
            };
        }
    }

    /// Frames dropped so far (replaced before the monitor took them).
    pub fn dropped(&self) -> u64 {
        self.lock().dropped
    }

    /// Frames handed to the monitor so far.
    pub fn delivered(&self) -> u64 {
        self.lock().delivered
    }
}

/// The image files of a directory (PNG or JPEG), sorted by name.
pub fn list_images(dir: &Path) -> Result<Vec<PathBuf>, LinkError> {
    let rd = std::fs::read_dir(dir).map_err(|e| LinkError::Io {
        what: dir.display().to_string(),
        source: e,
    })?;
    let mut v: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
        })
        .collect();
    v.sort();
    if v.is_empty() {
        return Err(LinkError::Format {
            path: dir.display().to_string(),
            message: "no .png/.jpg/.jpeg frames".into(),
        });
    }
    Ok(v)
}

fn deliver(slot: &LatestSlot, clock: &Clock, pace: Pace, start_s: f64, mut f: Frame) {
    match pace {
        Pace::RealTime => {
            let due = clock.at(start_s + f.source_time_s);
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
            f.time_s = clock.now_s();
            slot.put(f);
        }
        Pace::Replay => {
            f.time_s = clock.now_s();
            slot.put_waiting(f, Duration::from_secs(3600));
        }
    }
}

/// Plays image files at `fps` (decoding each when due); returns the thread.
pub fn spawn_image_files(
    paths: Vec<PathBuf>,
    fps: f64,
    expected_size: Option<(u32, u32)>,
    clock: Clock,
    slot: Arc<LatestSlot>,
    pace: Pace,
) -> JoinHandle<()> {
    std::thread::spawn(move || {
        let start_s = clock.now_s();
        for (i, p) in paths.iter().enumerate() {
            let source_time_s = i as f64 / fps.max(1e-3);
            let (image, note) = match image::open(p) {
                Ok(img) => {
                    let img = img.to_rgb8();
                    match expected_size {
                        Some((w, h)) if img.dimensions() != (w, h) => (
                            None,
                            Some(format!(
                                "{}: {}x{} but camera.json says {w}x{h}",
                                p.display(),
                                img.width(),
                                img.height()
                            )),
                        ),
                        _ => (Some(img), None),
                    }
                }
                Err(e) => (None, Some(format!("{}: {e}", p.display()))),
            };
            let f = Frame {
                index: i as u64,
                time_s: 0.0,
                source_time_s,
                image,
                note,
            };
            deliver(&slot, &clock, pace, start_s, f);
        }
        slot.close(None);
    })
}

/// Plays a video file at its container timestamps; returns the thread.
pub fn spawn_video(
    path: PathBuf,
    clock: Clock,
    slot: Arc<LatestSlot>,
    pace: Pace,
) -> Result<JoinHandle<()>, LinkError> {
    let reader = glidepath_video::VideoReader::open(&path).map_err(|e| LinkError::Format {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    Ok(std::thread::spawn(move || {
        let start_s = clock.now_s();
        let mut next_index = 0u64;
        let mut last_t = 0.0;
        for item in reader {
            let f = match item {
                Ok(v) => {
                    next_index = v.index + 1;
                    last_t = v.time_s;
                    Frame {
                        index: v.index,
                        time_s: 0.0,
                        source_time_s: v.time_s,
                        image: Some(v.image),
                        note: None,
                    }
                }
                Err(e) => {
                    let f = Frame {
                        index: next_index,
                        time_s: 0.0,
                        source_time_s: last_t,
                        image: None,
                        note: Some(format!("{}: {e}", path.display())),
                    };
                    next_index += 1;
                    f
                }
            };
            deliver(&slot, &clock, pace, start_s, f);
        }
        slot.close(None);
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(i: u64) -> Frame {
        Frame {
            index: i,
            time_s: i as f64,
            source_time_s: i as f64,
            image: None,
            note: None,
        }
    }

    #[test]
    fn keep_latest_drops_waiting_frames_and_counts_them() {
        let slot = LatestSlot::new();
        slot.put(frame(0));
        slot.put(frame(1));
        slot.put(frame(2));
        match slot.take(Duration::from_millis(10)) {
            Take::Frame(f) => assert_eq!(f.index, 2, "the newest frame"),
            other => panic!("{other:?}"),
        }
        assert_eq!(slot.dropped(), 2);
        assert!(matches!(
            slot.take(Duration::from_millis(10)),
            Take::Timeout
        ));
        slot.put(frame(3));
        slot.close(Some("end".into()));
        assert!(matches!(slot.take(Duration::ZERO), Take::Frame(f) if f.index == 3));
        assert!(matches!(slot.take(Duration::ZERO), Take::Closed(Some(n)) if n == "end"));
        assert_eq!(slot.delivered(), 2);
    }

    #[test]
    fn replay_pace_drops_nothing() {
        let slot = LatestSlot::new();
        let s2 = Arc::clone(&slot);
        let producer = std::thread::spawn(move || {
            for i in 0..20 {
                s2.put_waiting(frame(i), Duration::from_secs(10));
            }
            s2.close(None);
        });
        let mut got = Vec::new();
        loop {
            match slot.take(Duration::from_secs(10)) {
                Take::Frame(f) => {
                    std::thread::sleep(Duration::from_millis(2));
                    got.push(f.index)
                }
                Take::Closed(_) => break,
                Take::Timeout => panic!("producer stalled"),
            }
        }
        producer.join().unwrap();
        assert_eq!(got, (0..20).collect::<Vec<_>>());
        assert_eq!(slot.dropped(), 0);
    }

    #[test]
    fn a_slow_consumer_in_real_time_sees_drops() {
        let dir = std::env::temp_dir().join(format!("gp-link-frames-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for i in 0..10 {
            RgbImage::new(8, 6)
                .save(dir.join(format!("{i:06}.png")))
                .unwrap();
        }
        std::fs::write(dir.join("000010.png"), b"not a png").unwrap();
        let paths = list_images(&dir).unwrap();
        assert_eq!(paths.len(), 11);
        let slot = LatestSlot::new();
        let clock = Clock::start();
        let h = spawn_image_files(
            paths,
            100.0,
            Some((8, 6)),
            clock,
            Arc::clone(&slot),
            Pace::RealTime,
        );
        let mut seen = Vec::new();
        let mut bad = 0;
        loop {
            match slot.take(Duration::from_secs(5)) {
                Take::Frame(f) => {
                    if f.image.is_none() {
                        bad += 1;
                        assert!(f.note.unwrap().contains("000010.png"));
                    }
                    seen.push(f.index);
                    std::thread::sleep(Duration::from_millis(35)); // slower than 100 fps
                }
                Take::Closed(_) => break,
                Take::Timeout => panic!("stalled"),
            }
        }
        h.join().unwrap();
        assert!(slot.dropped() > 0, "a slow consumer must drop");
        assert_eq!(seen.len() as u64 + slot.dropped(), 11);
        assert!(seen.windows(2).all(|w| w[0] < w[1]), "in order: {seen:?}");
        assert_eq!(*seen.last().unwrap(), 10, "the last frame is never lost");
        assert_eq!(bad, 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
