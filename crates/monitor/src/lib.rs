//! glidepath-monitor.
