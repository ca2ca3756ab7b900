//! glidepath-video.
