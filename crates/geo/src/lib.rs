//! glidepath-geo.
