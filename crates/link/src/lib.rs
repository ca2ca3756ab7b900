//! glidepath-link.
