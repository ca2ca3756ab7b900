//! A scenario's `telemetry.csv` as the telemetry of a live run, matched to
//! the frames the way `glidepath run` matches them: image frames by frame
//! number, a video by time (the row at or just before the frame's time).
//!
//! The rows pass the same health rules as a live link: no row for a frame is
//! [`Health::NoData`], a row older than [`TelemetryConfig::stale_after_s`]
//! is [`Health::Stale`]; either way no sample is given, so the fail-safe
//! rules of [`crate::live::guard`] never let such a frame LAND.

use glidepath_io::TelemetryRow;

use crate::telemetry::{Activation, Health, LinkSample, TelemetryConfig};

/// How rows are matched to frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RowMatch {
    /// By frame number (image frames: one row per frame).
    Frame,
    /// By time: the row at or before the frame's time (a video).
    Time,
}

/// Recorded telemetry rows as the source of a live run.
#[derive(Debug, Clone)]
pub struct RowTelemetry {
    /// The rows, sorted by time.
    rows: Vec<TelemetryRow>,
    by: RowMatch,
    cfg: TelemetryConfig,
}

/// Half a millisecond: timestamps rounded differently by two recorders.
const TIME_SLACK_S: f64 = 5e-4;

impl RowTelemetry {
    /// The rows (any order), matched `by` frame or time, with the stale
    /// limit and activation of `cfg`.
    pub fn new(mut rows: Vec<TelemetryRow>, by: RowMatch, cfg: TelemetryConfig) -> RowTelemetry {
        rows.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
        RowTelemetry { rows, by, cfg }
    }

    /// How rows are matched.
    pub fn matching(&self) -> RowMatch {
        self.by
    }

    /// The row of frame `index` at source time `time_s`, if any.
    fn row(&self, index: u64, time_s: f64) -> Option<&TelemetryRow> {
        match self.by {
            RowMatch::Frame => self.rows.iter().find(|r| r.frame == index),
            RowMatch::Time => {
                let i = self
                    .rows
                    .partition_point(|r| r.time_s <= time_s + TIME_SLACK_S);
                i.checked_sub(1).and_then(|k| self.rows.get(k))
            }
        }
    }

    /// The health and, only when healthy, the sample for frame `index` at
    /// source time `time_s`; with it the frame's time in the telemetry's
    /// clock (the row's time when matched by frame, else `time_s`).
    pub fn at(&self, index: u64, time_s: f64) -> (f64, Health, Option<LinkSample>) {
        let Some(r) = self.row(index, time_s) else {
            return (time_s, Health::NoData, None);
        };
        let frame_time = match self.by {
            RowMatch::Frame => r.time_s,
            RowMatch::Time => time_s,
        };
        let age = frame_time - r.time_s;
        if age > self.cfg.stale_after_s {
            return (frame_time, Health::Stale { age_s: age }, None);
        }
        let landing_active = match self.cfg.activation {
            Activation::Always => true,
            Activation::Mission => r.landing_active,
            Activation::Distance {
                lat_deg,
                lon_deg,
                within_m,
            } => glidepath_geo::haversine_m(r.lat_deg, r.lon_deg, lat_deg, lon_deg) <= within_m,
        };
        let sample = LinkSample {
            time_s: r.time_s,
            lat_deg: r.lat_deg,
            lon_deg: r.lon_deg,
            alt_m: r.alt_m,
            roll_deg: r.roll_deg,
            pitch_deg: r.pitch_deg,
            heading_deg: r.heading_deg,
            ground_speed_mps: Some(r.ground_speed_mps).filter(|v| v.is_finite()),
            track_deg: Some(r.track_deg).filter(|v| v.is_finite()),
            landing_active,
            mission_seq: None,
        };
        (frame_time, Health::Ok, Some(sample))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::live::{guard, FailSafe};
    use glidepath_io::Decision;

    fn row(frame: u64, t: f64, landing: bool) -> TelemetryRow {
        TelemetryRow {
            frame,
            time_s: t,
            lat_deg: 51.0,
            lon_deg: -1.0,
            alt_m: 100.0,
            roll_deg: 0.0,
            pitch_deg: -3.0,
            heading_deg: 254.0,
            ground_speed_mps: 30.0,
            track_deg: 254.0,
            landing_active: landing,
        }
    }

    #[test]
    fn image_frames_take_the_row_of_their_number_and_its_time() {
        let rows = vec![row(0, 0.0, false), row(1, 4.25, true), row(2, 9.5, true)];
        let t = RowTelemetry::new(rows, RowMatch::Frame, TelemetryConfig::default());
        // The player's own clock (frame / fps) does not matter: the row does.
        let (ft, h, s) = t.at(1, 0.1);
        assert_eq!((ft, h), (4.25, Health::Ok));
        let s = s.unwrap_or_else(|| panic!("a sample for frame 1"));
        assert_eq!(s.time_s, 4.25);
        assert!(s.landing_active);
        assert!(!t.at(0, 0.0).2.is_some_and(|s| s.landing_active));
        // A frame without its row: no data, no sample.
        let (_, h, s) = t.at(7, 0.7);
        assert_eq!(h, Health::NoData);
        assert!(s.is_none());
    }

    #[test]
    fn a_video_takes_the_row_at_or_before_its_time_and_old_rows_are_stale() {
        let rows = vec![row(0, 1.0, true), row(1, 1.5, true), row(2, 5.0, true)];
        let cfg = TelemetryConfig {
            stale_after_s: 1.0,
            ..Default::default()
        };
        let t = RowTelemetry::new(rows, RowMatch::Time, cfg);
        assert_eq!(t.at(0, 0.5).1, Health::NoData, "before the first row");
        let (ft, h, s) = t.at(5, 1.7);
        assert_eq!((ft, h), (1.7, Health::Ok));
        assert_eq!(s.map(|s| s.time_s), Some(1.5));
        // 3.0 s: the newest row is 1.5 s old.
        let (_, h, s) = t.at(9, 3.0);
        assert!(matches!(h, Health::Stale { age_s } if (age_s - 1.5).abs() < 1e-9));
        assert!(s.is_none());
        // Past the end of the rows, the last row ages into stale too.
        assert!(matches!(t.at(99, 9.0).1, Health::Stale { .. }));
    }

    #[test]
    fn stale_or_missing_rows_never_give_land() {
        let rows = vec![row(0, 0.0, true), row(1, 0.1, true)];
        let t = RowTelemetry::new(rows, RowMatch::Time, TelemetryConfig::default());
        for (index, time) in [(0, -1.0), (5, 3.0), (50, 60.0)] {
            let (_, h, _) = t.at(index, time);
            assert_ne!(h, Health::Ok);
            let (d, why) = guard(Decision::Land, h, true, FailSafe::Standby, true);
            assert_eq!(d, Decision::Standby, "frame {index}");
            assert!(why.is_some());
        }
    }

    #[test]
    fn activation_by_distance_uses_the_row_s_position() {
        let rows = vec![row(0, 0.0, false)];
        let near = TelemetryConfig {
            activation: Activation::Distance {
                lat_deg: 51.001,
                lon_deg: -1.0,
                within_m: 1500.0,
            },
            ..Default::default()
        };
        let far = TelemetryConfig {
            activation: Activation::Distance {
                lat_deg: 52.0,
                lon_deg: -1.0,
                within_m: 1500.0,
            },
            ..Default::default()
        };
        let at = |cfg| {
            RowTelemetry::new(rows.clone(), RowMatch::Frame, cfg)
                .at(0, 0.0)
                .2
                .map(|s| s.landing_active)
        };
        assert_eq!(at(near), Some(true));
        assert_eq!(at(far), Some(false));
    }
}
