//! Flight profiles in the runway frame, with turbulence.

use crate::camera::Pose;
use crate::rng::Rng;

/// Glide-path angle, degrees.
pub const GLIDE_DEG: f64 = 3.0;
/// Height of the camera above the wheels at touchdown, metres.
pub const CAMERA_HEIGHT_M: f64 = 2.0;
/// Approach speed used for the coordinated bank angle, m/s.
pub const NOMINAL_SPEED_MPS: f64 = 34.0;
/// Angle of attack on the approach, degrees (body nose above the flight path).
pub const AOA_DEG: f64 = 2.0;

/// A flight profile.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Profile {
    /// A 3° glide path from 1350 m to touchdown.
    Nominal,
    /// Crosswind: crab angle 5–15°, drift, more roll.
    Crosswind,
    /// Drifts off the centre line and heads away; landing becomes wrong.
    OffTrack,
    /// Base leg with the runway out of view, then a turn onto final.
    TurnOntoFinal,
    /// Approach, then a go-around climbing over the runway.
    GoAround,
}

impl Profile {
    /// Every profile.
    pub const ALL: [Profile; 5] = [
        Profile::Nominal,
        Profile::Crosswind,
        Profile::OffTrack,
        Profile::TurnOntoFinal,
        Profile::GoAround,
    ];

    /// Name used on the command line and in `scenario.json`.
    pub fn name(self) -> &'static str {
        match self {
            Profile::Nominal => "nominal",
            Profile::Crosswind => "crosswind",
            Profile::OffTrack => "off-track",
            Profile::TurnOntoFinal => "turn-onto-final",
            Profile::GoAround => "go-around",
        }
    }

    /// Parses a name (as [`Profile::name`], also with `_`).
    pub fn parse(s: &str) -> Option<Profile> {
        let s = s.replace('_', "-").to_ascii_lowercase();
        Profile::ALL
            .into_iter()
            .find(|p| p.name() == s || (s == "turn" && *p == Profile::TurnOntoFinal))
    }
}

/// The aircraft's state at one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// Time, seconds.
    pub t: f64,
    /// Position and attitude.
    pub pose: Pose,
    /// Velocity, runway frame, m/s.
    pub vel: [f64; 3],
    /// Whether the landing waypoint is active.
    pub landing_active: bool,
}

impl State {
    /// Ground speed, m/s.
    pub fn ground_speed(&self) -> f64 {
        self.vel[0].hypot(self.vel[1])
    }
    /// Track relative to the runway heading, degrees clockwise.
    pub fn track_rel_deg(&self) -> f64 {
        (-self.vel[1]).atan2(self.vel[0]).to_degrees()
    }
    /// Horizontal distance to the landing point (flat runway frame), metres.
    pub fn ground_distance(&self) -> f64 {
        self.pose.pos[0].hypot(self.pose.pos[1])
    }
}

/// Smooth random signal: a sum of sines.
#[derive(Debug, Clone)]
struct Turb(Vec<(f64, f64, f64)>);

impl Turb {
    fn new(r: &mut Rng, amp: f64, f_lo: f64, f_hi: f64) -> Turb {
        let n = 4;
        Turb(
            (0..n)
                .map(|_| {
                    (
                        amp * r.range(0.5, 1.0) / (n as f64).sqrt(),
                        r.range(f_lo, f_hi),
                        r.range(0.0, std::f64::consts::TAU),
                    )
                })
                .collect(),
        )
    }
    fn at(&self, t: f64) -> f64 {
        self.0
            .iter()
            .map(|(a, f, p)| a * (std::f64::consts::TAU * f * t + p).sin())
            .sum()
    }
}

/// Seeded parameters of one flight.
#[derive(Debug, Clone)]
pub struct Flight {
    profile: Profile,
    duration: f64,
    y0: f64,
    crab: f64,
    drift_a: f64,
    drift_k: f64,
    drift_p: f64,
    side: f64,
    tau_s: f64,
    off_a: f64,
    x_ga: f64,
    lat: Turb,
    vert: Turb,
    roll: Turb,
    pitch: Turb,
    yaw: Turb,
}

const TURN_R: f64 = 320.0;
const TURN_B: f64 = 220.0;
const TURN_XF: f64 = -950.0;

fn glide_z(d: f64) -> f64 {
    CAMERA_HEIGHT_M + d.max(0.0) * GLIDE_DEG.to_radians().tan()
}

impl Flight {
    /// A flight of `duration` seconds for a profile and a trajectory seed.
    pub fn new(profile: Profile, seed: u64, duration: f64) -> Flight {
        let mut r = Rng::new(seed, 0x0046_4C54);
        let rough = if profile == Profile::Crosswind {
            2.5
        } else {
            1.0
        };
        Flight {
            profile,
            duration: duration.max(1.0),
            y0: r.range(-8.0, 8.0),
            crab: r.sign() * r.range(5.0, 15.0),
            drift_a: r.range(4.0, 10.0),
            drift_k: r.range(0.8, 2.0),
            drift_p: r.range(0.0, std::f64::consts::TAU),
            side: r.sign(),
            tau_s: r.range(0.25, 0.4),
            off_a: r.range(90.0, 160.0),
            x_ga: r.range(-450.0, -250.0),
            lat: Turb::new(&mut r, 1.5 * rough, 0.03, 0.15),
            vert: Turb::new(&mut r, 1.2, 0.04, 0.2),
            roll: Turb::new(&mut r, 1.5 * rough, 0.1, 0.8),
            pitch: Turb::new(&mut r, 0.7 * rough.sqrt(), 0.1, 0.9),
            yaw: Turb::new(&mut r, 0.6 * rough.sqrt(), 0.08, 0.6),
        }
    }

    /// The profile.
    pub fn profile(&self) -> Profile {
        self.profile
    }

    /// Path position (without turbulence) at normalised time `tau`, and whether landing is active.
    /// Outside `[0, 1]` the path extends smoothly (for derivatives at the ends).
    fn path(&self, tau: f64) -> ([f64; 3], bool) {
        match self.profile {
            Profile::Nominal => {
                let x = -1350.0 * (1.0 - tau);
                ([x, self.y0 * (1.0 - tau).powi(2), glide_z(-x)], true)
            }
            Profile::Crosswind => {
                let x = -1350.0 * (1.0 - tau);
                let y = self.y0 * (1.0 - tau)
                    + self.drift_a
                        * (std::f64::consts::TAU * self.drift_k * tau + self.drift_p).sin()
                        * (1.0 - tau).clamp(0.0, 1.0);
                ([x, y, glide_z(-x)], true)
            }
            Profile::OffTrack => {
                let x = -1350.0 + 1230.0 * tau;
                let mut y = self.y0 * (1.0 - tau).powi(2);
                if tau > self.tau_s {
                    let u = (tau - self.tau_s) / (1.0 - self.tau_s);
                    y += self.side * self.off_a * u * u;
                }
                ([x, y, glide_z(-x)], true)
            }
            Profile::TurnOntoFinal => {
                let arc = std::f64::consts::FRAC_PI_2 * TURN_R;
                let total = TURN_B + arc + (-TURN_XF);
                let s = tau * total;
                let p = if s < TURN_B {
                    [TURN_XF - TURN_R, self.side * (TURN_R + TURN_B - s)]
                } else if s < TURN_B + arc {
                    let th = (s - TURN_B) / TURN_R;
                    [
                        TURN_XF - TURN_R * th.cos(),
                        self.side * (TURN_R - TURN_R * th.sin()),
                    ]
                } else {
                    [TURN_XF + (s - TURN_B - arc), 0.0]
                };
                ([p[0], p[1], glide_z(total - s)], s >= TURN_B + arc / 2.0)
            }
            Profile::GoAround => {
                let x = -1100.0 + 1700.0 * tau;
                if x <= self.x_ga {
                    return ([x, self.y0 * (1.0 - tau), glide_z(-x)], true);
                }
                // flight-path angle ramps from -3° to +7° over 200 m, integrated
                let n = 64;
                let len = x - self.x_ga;
                let mut z = glide_z(-self.x_ga);
                for i in 0..n {
                    let xi = (i as f64 + 0.5) / n as f64 * len;
                    let g = -GLIDE_DEG + 10.0 * (xi / 200.0).min(1.0);
                    z += g.to_radians().tan() * len / n as f64;
                }
                ([x, self.y0 * (1.0 - tau), z], false)
            }
        }
    }

    fn position(&self, t: f64) -> [f64; 3] {
        let (p, _) = self.path(t / self.duration);
        let d = p[0].hypot(p[1]);
        let taper = (d / 300.0).min(1.0);
        [
            p[0],
            p[1] + self.lat.at(t) * taper,
            (p[2] + self.vert.at(t) * taper).max(0.5),
        ]
    }

    /// The state at time `t`.
    pub fn state(&self, t: f64) -> State {
        let h = 0.05;
        let p = self.position(t);
        let a = self.position(t - h);
        let b = self.position(t + h);
        let vel = [
            (b[0] - a[0]) / (2.0 * h),
            (b[1] - a[1]) / (2.0 * h),
            (b[2] - a[2]) / (2.0 * h),
        ];
        let track = |t: f64| {
            let a = self.position(t - h);
            let b = self.position(t + h);
            (-(b[1] - a[1])).atan2(b[0] - a[0])
        };
        // turn rate over a 3 s window gives a smooth coordinated roll
        let w = 1.5;
        let mut dtr = track(t + w) - track(t - w);
        while dtr > std::f64::consts::PI {
            dtr -= std::f64::consts::TAU;
        }
        while dtr < -std::f64::consts::PI {
            dtr += std::f64::consts::TAU;
        }
        let omega = dtr / (2.0 * w);
        let v = vel[0].hypot(vel[1]);
        // coordinated bank for the path's curvature at the nominal approach
        // speed, so that attitude does not depend on how fast the frames are played
        let curvature = omega / v.max(1.0);
        let roll = (NOMINAL_SPEED_MPS * NOMINAL_SPEED_MPS * curvature / 9.81)
            .atan()
            .to_degrees();
        let gamma = vel[2].atan2(v.max(1e-6)).to_degrees();
        let crab = if self.profile == Profile::Crosswind {
            self.crab
        } else {
            0.0
        };
        let tr = (-vel[1]).atan2(vel[0]).to_degrees();
        let (_, active) = self.path(t / self.duration);
        State {
            t,
            pose: Pose {
                pos: p,
                roll_deg: roll + self.roll.at(t),
                pitch_deg: gamma + AOA_DEG + self.pitch.at(t),
                yaw_deg: tr + crab + self.yaw.at(t),
            },
            vel,
            landing_active: active,
        }
    }
}

/// Whether landing from a state is right: offset, track and height within limits.
///
/// Limits: |lateral| <= 10 m + 4 % of the distance; |track - runway heading| <= 10°;
/// |height - 3° glide path| <= 8 m + 30 % of the glide-path height.
pub fn on_track(s: &State) -> bool {
    let d = s.ground_distance();
    let lat_ok = s.pose.pos[1].abs() <= 10.0 + 0.04 * d;
    let trk_ok = s.track_rel_deg().abs() <= 10.0;
    let gz = glide_z(-s.pose.pos[0]);
    let vert_ok = (s.pose.pos[2] - gz).abs() <= 8.0 + 0.3 * (gz - CAMERA_HEIGHT_M);
    lat_ok && trk_ok && vert_ok
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nominal_ends_at_touchdown_on_track() {
        let f = Flight::new(Profile::Nominal, 3, 40.0);
        let s0 = f.state(0.0);
        let s1 = f.state(40.0);
        assert!((s0.ground_distance() - 1350.0).abs() < 15.0);
        assert!(s1.ground_distance() < 5.0);
        assert!(s1.pose.pos[2] < 4.0 && s1.pose.pos[2] > 0.0);
        assert!(on_track(&s0) && on_track(&f.state(20.0)));
    }

    #[test]
    fn crosswind_heading_differs_from_track() {
        let f = Flight::new(Profile::Crosswind, 4, 40.0);
        let s = f.state(10.0);
        let diff = (s.pose.yaw_deg - s.track_rel_deg()).abs();
        assert!(diff > 3.0, "{diff}");
        assert!(on_track(&s));
    }

    #[test]
    fn off_track_ends_off_track() {
        let f = Flight::new(Profile::OffTrack, 5, 40.0);
        assert!(on_track(&f.state(1.0)));
        assert!(!on_track(&f.state(40.0)));
    }

    #[test]
    fn turn_starts_on_base_and_becomes_active() {
        let f = Flight::new(Profile::TurnOntoFinal, 6, 40.0);
        let s0 = f.state(0.0);
        assert!(s0.track_rel_deg().abs() > 80.0 && !s0.landing_active);
        let s1 = f.state(40.0);
        assert!(s1.landing_active && s1.track_rel_deg().abs() < 5.0);
        let mid = f.state(12.0);
        assert!(mid.pose.roll_deg.abs() > 10.0, "{}", mid.pose.roll_deg);
    }

    #[test]
    fn go_around_climbs() {
        let f = Flight::new(Profile::GoAround, 7, 40.0);
        let end = f.state(40.0);
        assert!(end.pose.pos[2] > 40.0 && !end.landing_active && !on_track(&end));
    }
}
