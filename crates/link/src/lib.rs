//! glidepath-link: the links between glidepath and the aircraft.
//!
//! - [`telemetry::TelemetryState`]: a pure state machine fed with MAVLink
//!   messages (and X-Plane records) and their receive times; it learns the
//!   landing sequence from the mission, follows the current waypoint, rejects
//!   out-of-order and invalid data and reports what it has as a
//!   [`telemetry::LinkSample`], never a stale one as fresh.
//! - [`mission::MissionSync`]: the mission download (MISSION_REQUEST_LIST,
//!   MISSION_COUNT, MISSION_REQUEST_INT, MISSION_ITEM_INT, MISSION_ACK) with
//!   timeouts and bounded retries.
//! - [`xplane`]: X-Plane's UDP "DATA" output (records 17, 20 and optionally 3, 18).
//! - [`tlog`]: recorded MAVLink logs (`.tlog`) as telemetry, aligned by time.
//! - [`rows`]: a scenario's `telemetry.csv` as telemetry, matched to the
//!   frames by number (images) or time (a video).
//! - [`decision_out::DecisionLink`]: the decision back to the autopilot:
//!   STATUSTEXT on every change, NAMED_VALUE_FLOAT values, and the go-around
//!   command (only when allowed), resent until acknowledged.
//! - [`conn`]: MAVLink connections (UDP, TCP, serial) through the `mavlink` crate.
//! - [`live`]: the live loop around the monitor, with the fail-safe rules.
//! - [`frames`]: frame sources for live runs (image directory, video file at
//!   its real rate) behind a keep-latest slot that counts dropped frames.
//! - [`rtp`]: RTP packets and the H.264 depacketizer (RFC 6184: single NAL
//!   unit, STAP-A, FU-A), with the loss policy.
//! - [`stream`]: network cameras as a frame source: RTP/H.264 over UDP, an SDP
//!   file, or RTSP (the `retina` client), decoded by OpenH264.

pub mod conn;
pub mod decision_out;
pub mod frames;
pub mod live;
pub mod mission;
pub mod rows;
pub mod rtp;
pub mod stream;
pub mod telemetry;
pub mod tlog;
pub mod xplane;

pub use mavlink::dialects::ardupilotmega::MavMessage;
pub use mavlink::MavHeader;

/// Errors of the link layer.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// A connection string that cannot be used.
    #[error("connection {address:?}: {message}")]
    Connect {
        /// The connection string as given.
        address: String,
        /// What went wrong.
        message: String,
    },
    /// An I/O error on a named file or socket.
    #[error("{what}: {source}")]
    Io {
        /// The file or socket.
        what: String,
        /// The error.
        source: std::io::Error,
    },
    /// A network stream that gave no usable picture.
    #[error("no usable video: {message}")]
    Stream {
        /// The stream as given (without a password).
        stream: String,
        /// What was received and why nothing decoded (names the stream).
        message: String,
    },
    /// A file that is not what it should be.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong, with the byte offset or frame where known.
        message: String,
    },
}
