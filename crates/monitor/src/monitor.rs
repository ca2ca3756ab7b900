//! The per-frame loop: activation, detection, tracking, refinement, decision.

use std::time::Instant;

use glidepath_features::{
    find_homography, find_similarity, match_grouped, Extractor, FeatureKind, Groups, Match,
    RansacParams,
};
use glidepath_geo::{haversine_m, LocalFrame};
use glidepath_guidance::{Lens, RunwayModel};
use glidepath_io::{Camera, Decision, Runway, Source};
use glidepath_track::{Rect, Tracker, TrackerKind};
use image::RgbImage;

use crate::config::{
    Config, DecisionMode, DetectConfig, FitModel, GapAction, StaleAction, TelemetryMode,
    TrackerChoice,
};
use crate::continuity::{Glimpse, MIN_CONTINUITY, MIN_STAYED};
use crate::decision::{DecisionEngine, Evidence};
use crate::geometry::{
    apply_homography, bbox_area, check_polygon_general, iou, min_corner_ahead_m, near_below_far,
    near_edge_px, quad_bbox, visible_area, visible_bbox, BBox, Quad, Reject,
};
use crate::guided::{guided_matches, FrameGrid, GuideFrame, GuideSource, Radii};
use crate::library::{Reference, ReferenceLibrary};
use crate::lights::{detect_lights, edges_lit};
use crate::plane::{dlt, fit_plane_pose, polish, Ground, PlaneFit, PlanePose, PlaneRansac};
use crate::plane_track::{plane_confidence, PlaneTrack};
use crate::pose::PoseEstimator;
use crate::raster::{downscale_rgb, gray_crop};
use crate::search::{
    search, standing_out, worth_a_closer_look, SearchReference, Templates, SEARCH_LOOKS,
};
use crate::verify::{BandPassed, Confirmed, Support, POSE_SLACK_PX};
use crate::{FrameInput, FrameRecord, MonitorError, TelemetrySample};

/// A clipped outline is rejected when every runway corner is at least this far
/// ahead of the aircraft along its heading (metres; generous for GNSS error).
const CLIPPED_MIN_AHEAD_M: f64 = 150.0;

/// Ground points further than this from the runway frame's origin (metres) are
/// not used: near the horizon a ray's ground point is ill-conditioned.
const MAX_GROUND_M: f64 = 20_000.0;

/// Counters over a run, for the summary.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MonitorStats {
    /// Frames stepped.
    pub frames: u64,
    /// Frames on which the monitor was active.
    pub active_frames: u64,
    /// Frames on which SIFT detection ran.
    pub detect_runs: u64,
    /// Detections accepted.
    pub detections: u64,
    /// Candidate detections rejected by the geometric checks.
    pub rejected: u64,
    /// Tracker restarts because the tracked box disagreed with a fresh detection.
    pub disagreements: u64,
    /// Detections accepted by matching the keyframe (no library reference passed).
    pub keyframe_detections: u64,
    /// Detections accepted from matches pooled over frames (`detect.pool_frames`).
    pub pooled_detections: u64,
    /// Frames on which the tracker reported a loss.
    pub tracker_losses: u64,
    /// Frames that failed to decode.
    pub decode_failures: u64,
    /// Frames during a telemetry gap.
    pub telemetry_gaps: u64,
    /// Frames whose view did not continue the last one where the runway was
    /// (a cut, a gap, a restart): searched afresh, nothing inherited.
    pub content_jumps: u64,
}

/// Weak similarity fits checked against the pixels per frame, the most
/// inliers near the runway first (each check scans the whole frame).
const WEAK_SIMILARITY_CHECKS: usize = 3;

/// Without a runway survey the box tracker starts only from a box at least
/// this many pixels across both ways: a narrower template holds too few
/// pixels to follow.
const MIN_TRACK_PX: f64 = 8.0;

/// A 3×3 matrix, row-major.
type M3 = [[f64; 3]; 3];

/// Inliers a reference's similarity needs before the frame is searched again,
/// closer, where it puts the reference (`detect.zoom`): 4, twice the 2 points
/// that fix a similarity, so that the guess is over-determined.
const ZOOM_MIN_INLIERS: usize = 4;

/// How far around the runway's box in a reference its matches count as the
/// runway's neighbourhood, as a fraction of the box's size on every side (see
/// `runway_support`): half, midway to the edge of the context a reference is
/// usually cut with (one runway size).
const RUNWAY_NEIGHBOURHOOD: f64 = 0.5;

/// Largest roll between a reference and the frame a similarity may show,
/// degrees: an approach is flown within some 30° of bank, so two views of it
/// differ by less; a fit turning the reference further matched something else.
const MAX_ROLL_CHANGE_DEG: f64 = 45.0;

/// Smallest side of the region a closer look searches, pixels: SIFT's
/// coarsest octaves need some room around a runway a few pixels across.
const ZOOM_MIN_PX: f64 = 160.0;

/// A successful detection.
#[derive(Debug, Clone)]
struct Detection {
    corners: Option<Quad>,
    bbox: BBox,
    /// The library reference it descends from (the winner, or the keyframe's).
    lib_index: usize,
    /// `references.json` index when a library reference won (None for a keyframe).
    reference: Option<usize>,
    inliers: usize,
    /// Inliers among the ratio-test matches alone (`inliers` without guided
    /// matching's): what the track rules weigh, since a pose extrapolated from
    /// far-away matches gains guided support as easily as a right one.
    strength: usize,
    matches: usize,
    /// Keyframe links since the last library detection (0 = a library reference won).
    chain: u32,
    /// The map from the reference polygon's space to this frame, and the sign of
    /// its w in front of the camera.
    h: M3,
    w_sign: f64,
    /// The camera pose over the runway plane, when the plane model was fitted.
    pose: Option<PlanePose>,
    /// The frame's keypoints (full-resolution pixels) and descriptors, to become the keyframe.
    frame_features: Option<FrameFeatures>,
    /// Found from the runway's lights (see [`crate::lights`]), not from a reference.
    lights: bool,
    /// Chained from a keyframe the lights seeded (see `Monitor::detect`): it
    /// may only confirm a track it agrees with, never place or replace one.
    confirm_only: bool,
    /// Fitted to the matches of this many frames (see [`PoolFrame`]); 1 for one frame.
    pooled_frames: usize,
    /// Confirmed by the pixels rather than by enough matches (a weak pose or
    /// the predicted view, see [`crate::verify`]): what they showed. Such a
    /// detection places this frame's box only and starts no track (a box
    /// tracker started on a runway a few pixels across, often partly out of
    /// the frame, follows the background), so the next frame is searched
    /// whole again.
    verified: Option<(Support, Confirmed)>,
}

/// A runway leaving the frame through a side takes the plane track's corners
/// with it, and the track ends while a sliver of runway is still in view (an
/// off-track approach at close range). The last map then keeps moving by the
/// track's last frame-to-frame image motion, for at most `track.max_age_s`,
/// while its visible part stays at least `detect.min_area_px`. Detection runs
/// on every coasting frame, and any accepted detection ends the coast. At
/// night a coast whose predicted runway has edge lights along both sides (see
/// [`crate::lights::edges_lit`]) starts its age again: past the threshold the
/// lights detector has no bar to find, but the rows still show where the
/// runway is across the image.
#[derive(Debug, Clone, Copy)]
struct Coast {
    h: M3,
    w_sign: f64,
    motion: M3,
    since_s: f64,
    /// With telemetry: the attitude at the last frame the map was moved to,
    /// and the last motion with the camera's rotation taken out (see
    /// [`camera_rotation`]). Each coasted frame then moves by the rotation the
    /// attitude reports, then by that residual: the aircraft's weaving, which
    /// a constant image motion cannot follow, comes from the autopilot.
    attitude: Option<(Att, M3)>,
}

/// Body (forward, right, down) to north-east-down rotation, from telemetry.
type Att = nalgebra::Matrix3<f64>;

/// A frame's keypoints (full-resolution pixels), descriptors and their detectors' groups.
type FrameFeatures = (Vec<[f64; 2]>, Vec<[u8; 128]>, Groups);

/// A homography fit that passed every check.
struct Fit {
    corners: Option<Quad>,
    bbox: BBox,
    inliers: usize,
    /// Inliers among the ratio-test matches alone (before guided matching).
    strength: usize,
    /// With guided matching: the correspondences the pose was refitted to.
    guided_matches: Option<usize>,
    h: M3,
    w_sign: f64,
    pose: Option<PlanePose>,
    /// A similarity with fewer inliers near the runway than
    /// `detect.min_runway_inliers` (at least `detect.weak_min_inliers`): no
    /// detection, but kept for the photometric check (see [`crate::verify`]).
    weak: bool,
}

/// A frame of this approach whose runway a detection established. When no
/// library reference gives an acceptable detection, the frame is matched against
/// the keyframe: it was seen moments ago, in the same light and weather and from
/// nearly the same pose, so it still matches when the runway has grown or the
/// weather differs from the prior flight's. The runway polygon stays in the
/// library reference's space and the maps are chained, so a polygon partly
/// behind the camera is clipped exactly as for a library reference.
#[derive(Debug, Clone)]
struct Keyframe {
    points: Vec<[f64; 2]>,
    descriptors: Vec<[u8; 128]>,
    groups: Groups,
    /// Reference polygon space → keyframe, and the sign of w in front.
    h: M3,
    w_sign: f64,
    corners: Quad,
    has_corners: bool,
    lib_index: usize,
    chain: u32,
    time_s: f64,
    /// Its chain started from a lights detection (see `detect`).
    from_lights: bool,
    /// With the plane model: the keyframe's keypoints on the runway plane (from
    /// its own pose; `None` for rays that miss the ground).
    ground: Option<Vec<Option<Ground>>>,
}

/// What a frame's features are matched against.
#[derive(Clone, Copy)]
enum Target<'a> {
    /// A library reference (index into the library).
    Library(usize),
    /// The keyframe.
    Keyframe(&'a Keyframe),
}

/// The correspondences RANSAC fits the plane pose to: plane points, normalised
/// frame points, the descriptor distance of each match, and `total`, the number
/// of good matches (the inlier ratio is taken over all of them, also those
/// without a plane point).
#[derive(Clone, Copy)]
struct Seed<'a> {
    ground: &'a [Ground],
    norm: &'a [[f64; 2]],
    distance: &'a [f32],
    total: usize,
}

/// Guided matching starts from a RANSAC pose with at least this many inliers
/// (four fix the pose; a fifth has to agree with it).
const GUIDED_MIN_SEED: usize = 5;

/// A seed with fewer than `detect.min_inliers` inliers is rescued only if
/// guided matching adds at least this many.
const GUIDED_MIN_GAIN: usize = 4;

/// A guided match's descriptor distance may be this many times the largest of
/// the seed's inliers.
const GUIDED_DISTANCE_SLACK: f32 = 1.25;

/// The ratio-test matches of a full-frame search that found no runway, kept
/// for pooling with the next ones (`detect.pool_frames`): one far or hazy
/// frame gives 5 to 7 correct matches, fewer than a detection needs, but the
/// same runway seen a moment later gives others. A past frame's points reach
/// the present through the camera's rotation between the two attitudes
/// (unmoved when neither frame has one: no telemetry); the translation is
/// neglected. Measured on the runway corners 1 km out at 5 fps (2026-12-15,
/// before the mount was modelled):
/// 0.7-2.2 px off two or three frames back on a straight approach, within RANSAC's
/// threshold, but 1-4 px one frame back and 4-12 px two or three back in the
/// turn onto final, where the older frames' matches then drop out as outliers.
struct PoolFrame {
    time_s: f64,
    /// From telemetry, if any.
    attitude: Option<Att>,
    /// Per library reference (its index): the matches.
    matches: Vec<(usize, Vec<PoolMatch>)>,
}

/// A pooled match: the reference keypoint, its plane point, and the
/// normalised frame point it matched.
type PoolMatch = (usize, Ground, [f64; 2]);

/// A frame's features that no reference matched, handed from `detect_sift`
/// to the lights detector and a keyframe seeded by it (see `Monitor::detect`).
struct UnmatchedFrame {
    frame: FramePoints,
    factor: f64,
    size: (u32, u32),
    /// Its matches for pooling, when this was a full-frame acquisition search
    /// (see [`PoolFrame`]).
    pool: Option<PoolFrame>,
    /// Poses of the references tried that failed only on their inlier count,
    /// for the photometric check (see [`crate::verify`]).
    weak: Vec<Detection>,
    /// A homography fit of the best-matched references where no similarity
    /// fitted, the last resort (see [`Monitor::perspective_fit`]).
    perspective: Option<Detection>,
}

/// The frame's keypoints: full-resolution pixels, and normalised image
/// coordinates (undistorted) for the plane model.
struct FramePoints {
    pixels: Vec<[f64; 2]>,
    normalised: Vec<Option<[f64; 2]>>,
    descriptors: Vec<[u8; 128]>,
    groups: Groups,
    /// The pixels bucketed for guided matching (with the plane model and
    /// `detect.guided`).
    grid: Option<FrameGrid>,
}

/// What the plane model needs, built once per flight: the lens, the runway
/// rectangle, and every reference keypoint's point on the runway plane.
#[derive(Debug, Clone)]
struct PlaneGeometry {
    lens: Lens,
    model: RunwayModel,
    /// Per library reference: its keypoints on the plane (`None` for a keypoint
    /// above the reference's horizon), or `None` without runway corners.
    references: Vec<Option<Vec<Option<Ground>>>>,
    /// Per library reference: its map to the plane (`None` without runway corners).
    planes: Vec<Option<ReferencePlane>>,
}

impl PlaneGeometry {
    fn new(camera: &Camera, runway: &Runway, lib: &ReferenceLibrary) -> Option<PlaneGeometry> {
        let lens = Lens::new(camera).ok()?;
        let model = RunwayModel::from_runway(runway).ok()?;
        let planes: Vec<Option<ReferencePlane>> = lib
            .references
            .iter()
            .map(|r| ReferencePlane::new(r, camera, &lens, &model))
            .collect();
        let references = lib
            .references
            .iter()
            .zip(&planes)
            .map(|(r, map)| reference_ground(r, map.as_ref()?, &lens))
            .collect();
        Some(PlaneGeometry {
            lens,
            model,
            references,
            planes,
        })
    }

    fn normalised(&self, p: [f64; 2]) -> Option<[f64; 2]> {
        self.lens
            .pixel_to_normalised(p[0], p[1])
            .ok()
            .map(|(x, y)| [x, y])
            .filter(|q| q[0].is_finite() && q[1].is_finite())
    }
}

/// A reference's keypoints on the runway plane, through the homography from its
/// runway corners (references.json) to the runway rectangle (runway.json). A
/// reference taken with this camera (same image size) is undistorted first.
fn reference_ground(
    r: &Reference,
    map: &ReferencePlane,
    lens: &Lens,
) -> Option<Vec<Option<Ground>>> {
    Some(
        r.features
            .keypoints
            .iter()
            .map(|k| {
                let g = map.to_ground(lens, [k.x as f64, k.y as f64])?;
                (g[0].hypot(g[1]) <= MAX_GROUND_M).then_some(g)
            })
            .collect(),
    )
}

/// A reference's map to the runway plane: the homography from its runway
/// corners (undistorted when it was taken with this camera) to the runway
/// rectangle, the sign of its `w` on the reference's ground, and its inverse.
#[derive(Debug, Clone)]
struct ReferencePlane {
    to_plane: nalgebra::Matrix3<f64>,
    from_plane: nalgebra::Matrix3<f64>,
    sign: f64,
    same_camera: bool,
}

impl ReferencePlane {
    fn new(
        r: &Reference,
        camera: &Camera,
        lens: &Lens,
        model: &RunwayModel,
    ) -> Option<ReferencePlane> {
        if !r.has_corners {
            return None;
        }
        let same_camera = r.width == camera.width && r.height == camera.height;
        let src: Vec<[f64; 2]> = r
            .corners
            .iter()
            .map(|&c| undistorted(lens, same_camera, c))
            .collect::<Option<_>>()?;
        let hm = dlt(&src, &model.corners, &[0, 1, 2, 3])?;
        let w = |p: [f64; 2]| hm[(2, 0)] * p[0] + hm[(2, 1)] * p[1] + hm[(2, 2)];
        let ws: Vec<f64> = src.iter().map(|&p| w(p)).collect();
        let sign = if ws.iter().all(|&v| v > 0.0) {
            1.0
        } else if ws.iter().all(|&v| v < 0.0) {
            -1.0
        } else {
            return None;
        };
        Some(ReferencePlane {
            to_plane: hm,
            from_plane: hm.try_inverse()?,
            sign,
            same_camera,
        })
    }

    /// The ground point a reference pixel shows (None above its horizon).
    fn to_ground(&self, lens: &Lens, p: [f64; 2]) -> Option<Ground> {
        let p = undistorted(lens, self.same_camera, p)?;
        let v = self.to_plane * nalgebra::Vector3::new(p[0], p[1], 1.0);
        if v[2].is_nan() || v[2] * self.sign <= 0.0 {
            return None;
        }
        let g = [v[0] / v[2], v[1] / v[2]];
        (g[0].is_finite() && g[1].is_finite()).then_some(g)
    }

    /// The reference pixel showing a ground point (None beyond its horizon).
    fn to_pixel(&self, lens: &Lens, g: Ground) -> Option<[f64; 2]> {
        let v = self.from_plane * nalgebra::Vector3::new(g[0], g[1], 1.0);
        // The inverse's w has the sign of 1 / (the forward map's w).
        if v[2].is_nan() || v[2] * self.sign <= 0.0 {
            return None;
        }
        let q = [v[0] / v[2], v[1] / v[2]];
        if !(q[0].is_finite() && q[1].is_finite()) {
            return None;
        }
        Some(if self.same_camera {
            lens.normalised_to_pixel(q[0], q[1])
        } else {
            q
        })
    }
}

/// A reference pixel in the plane the corner homography starts from:
/// undistorted normalised coordinates for a reference taken with this camera,
/// the pixel itself otherwise.
fn undistorted(lens: &Lens, same_camera: bool, p: [f64; 2]) -> Option<[f64; 2]> {
    if same_camera {
        lens.pixel_to_normalised(p[0], p[1])
            .ok()
            .map(|(x, y)| [x, y])
    } else {
        Some(p)
    }
}

/// The landing monitor. Create once per flight; call [`Monitor::step`] per frame.
pub struct Monitor {
    cfg: Config,
    lib: ReferenceLibrary,
    camera: Camera,
    runway: Option<Runway>,
    threshold_frame: Option<LocalFrame>,
    /// The vision-only pose estimator (runway.json and `[pose]`), built once.
    pose: Option<PoseEstimator>,
    /// The plane model's geometry (runway.json, `detect.plane_pose`), built once.
    plane: Option<PlaneGeometry>,
    /// The plane pose of this frame's accepted detection, if any.
    frame_pose: Option<PlanePose>,
    /// The last accepted detection's plane pose and time, and the camera's
    /// velocity (runway frame, m/s) between the last two such detections.
    det_pose: Option<(f64, PlanePose)>,
    pose_velocity: Option<nalgebra::Vector3<f64>>,
    /// The frames' detector(s), without and with SIFT's doubled first octave.
    sift: Extractor,
    sift_up: Extractor,
    engine: DecisionEngine,
    tracker: Option<Box<dyn Tracker>>,
    tracker_scale: u32,
    /// The plane track (`track.planar`); the box tracker runs only without it.
    plane_track: Option<PlaneTrack>,
    /// Reference polygon and whether it is the runway's (for the plane track's polygon).
    plane_corners: Option<(Quad, bool)>,
    /// The plane track's polygon space is the runway plane in metres (a
    /// detection with a camera pose started it).
    plane_metric: bool,
    /// The plane track's last map (polygon space → frame, with its sign of w)
    /// and the image motion between its last two frames.
    plane_last: Option<(M3, f64)>,
    plane_motion: Option<M3>,
    /// The attitude (telemetry) at the plane track's last two frames.
    plane_att: [Option<Att>; 2],
    /// Coasting on the plane track's last image motion after the runway left
    /// through a side of the frame (see [`Coast`]).
    coast: Option<Coast>,
    /// The detection refused on the previous detection attempt for disagreeing
    /// with the track, and the track's box then (see [`corroborates`]), and
    /// whether it was matched to the library (no keyframe, no lights).
    refused: Option<((BBox, BBox), bool)>,
    /// Last reported box and polygon (full-resolution pixels).
    last_box: Option<BBox>,
    /// This frame's box, and the previous frame's, were placed by the
    /// pixels alone (see `Detection::verified`): no prior for the
    /// next detection, nothing to coast on.
    view_box: bool,
    last_view_box: bool,
    last_corners: Option<Quad>,
    /// Box and polygon of the last accepted detection (to move the polygon with the track).
    det_box: Option<BBox>,
    det_corners: Option<Quad>,
    frames_since_detect: u32,
    last_detection_t: Option<f64>,
    /// The last time a detection confirmed the track without placing it (see
    /// `Detection::confirm_only`): fresh evidence, not a new box.
    last_confirmed_t: Option<f64>,
    last_ref: Option<usize>,
    keyframe: Option<Keyframe>,
    /// Recent full-frame searches that found no runway, oldest first (see [`PoolFrame`]).
    pool: Vec<PoolFrame>,
    /// The runway's growth rate from the last two detections: d ln(size) / dt, 1/s.
    growth: Option<f64>,
    seen_telemetry: bool,
    was_active: bool,
    /// Smoothed frame interval, seconds (for the time windows that must span a refinement period).
    frame_dt: Option<f64>,
    last_time: Option<f64>,
    /// Where the runway was in the last frame that placed it, for the
    /// continuity test (see [`crate::continuity`]); kept only in video mode
    /// without a runway survey.
    glimpse: Option<Glimpse>,
    /// The references cut and scaled for the picture search (see
    /// [`crate::search`]), made at its first use for the frame's size.
    search: Option<Templates>,
    /// Its worker threads when `threads` > 1, started at its first use.
    search_pool: Option<rayon::ThreadPool>,
    stats: MonitorStats,
}

impl std::fmt::Debug for Monitor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Monitor")
            .field("references", &self.lib.references.len())
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

/// An error unless the library's references were described by the detector(s) the
/// configuration names (a SIFT-only library has nothing for SURF's frame features to
/// match, and the other way round).
fn check_library_kind(lib: &ReferenceLibrary, kind: FeatureKind) -> Result<(), MonitorError> {
    if lib.kind == kind {
        return Ok(());
    }
    Err(MonitorError::Setup(format!(
        "the reference library holds {} features but `features.kind` is {kind}: \
         build it with the same configuration",
        lib.kind
    )))
}

fn make_tracker(choice: TrackerChoice) -> Option<Box<dyn Tracker>> {
    let kind = match choice {
        TrackerChoice::None => return None,
        TrackerChoice::Csrt => TrackerKind::Csrt,
        TrackerChoice::Kcf => TrackerKind::Kcf,
        TrackerChoice::Mosse => TrackerKind::Mosse,
    };
    Some(glidepath_track::create(kind))
}

impl Monitor {
    /// A monitor for one flight. Fails on an unusable camera, runway or library.
    pub fn new(
        config: Config,
        library: ReferenceLibrary,
        camera: Camera,
        runway: Option<Runway>,
    ) -> Result<Monitor, MonitorError> {
        config.validate().map_err(|message| MonitorError::Config {
            path: Default::default(),
            message,
        })?;
        if library.references.is_empty() {
            return Err(MonitorError::NoReferences {
                dir: Default::default(),
                problems: library.problems.clone(),
            });
        }
        if camera.width < 16 || camera.height < 16 {
            return Err(MonitorError::Setup(format!(
                "camera.json: image size {}x{} is too small",
                camera.width, camera.height
            )));
        }
        if !(camera.fx > 0.0 && camera.fy > 0.0 && camera.fx.is_finite() && camera.fy.is_finite()) {
            return Err(MonitorError::Setup(
                "camera.json: fx and fy must be positive".into(),
            ));
        }
        if let Some(r) = &runway {
            if !(r.width_m > 0.0 && r.width_m.is_finite()) {
                return Err(MonitorError::Setup(
                    "runway.json: width_m must be positive".into(),
                ));
            }
        }
        let config = config.effective(camera.width);
        let pose = runway
            .as_ref()
            .and_then(|r| PoseEstimator::new(r, &config.pose));
        let plane = match (&runway, config.detect.plane_pose) {
            (Some(r), true) => PlaneGeometry::new(&camera, r, &library),
            _ => None,
        };
        let threshold_frame = runway
            .as_ref()
            .map(|r| LocalFrame::new(r.threshold.lat, r.threshold.lon, r.threshold.alt_m));
        check_library_kind(&library, config.features.feature_kind())?;
        let extractor = |upsample| {
            Extractor::new(
                config.features.feature_kind(),
                config.sift.frame_params(config.threads, upsample),
                config.features.surf_params(config.sift.max_frame_features),
            )
        };
        let (sift, sift_up) = (extractor(false), extractor(true));
        let engine = DecisionEngine::new(config.decision.clone());
        Ok(Monitor {
            cfg: config,
            lib: library,
            camera,
            runway,
            threshold_frame,
            pose,
            plane,
            frame_pose: None,
            det_pose: None,
            pose_velocity: None,
            sift,
            sift_up,
            engine,
            tracker: None,
            tracker_scale: 1,
            plane_track: None,
            plane_corners: None,
            plane_metric: false,
            plane_last: None,
            plane_motion: None,
            plane_att: [None, None],
            coast: None,
            refused: None,
            last_box: None,
            view_box: false,
            last_view_box: false,
            last_corners: None,
            det_box: None,
            det_corners: None,
            frames_since_detect: 0,
            last_detection_t: None,
            last_confirmed_t: None,
            last_ref: None,
            keyframe: None,
            pool: Vec::new(),
            growth: None,
            seen_telemetry: false,
            was_active: false,
            frame_dt: None,
            last_time: None,
            glimpse: None,
            search: None,
            search_pool: None,
            stats: MonitorStats::default(),
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// The reference library.
    pub fn library(&self) -> &ReferenceLibrary {
        &self.lib
    }

    /// Counters so far.
    pub fn stats(&self) -> &MonitorStats {
        &self.stats
    }

    fn reset_vision(&mut self) {
        self.drop_track();
        self.refused = None;
        self.last_box = None;
        self.last_corners = None;
        self.det_box = None;
        self.det_corners = None;
        self.frames_since_detect = 0;
        self.last_detection_t = None;
        self.last_confirmed_t = None;
        self.last_ref = None;
        self.keyframe = None;
        self.pool.clear();
        self.growth = None;
        self.det_pose = None;
        self.pose_velocity = None;
        self.view_box = false;
        self.last_view_box = false;
        self.glimpse = None;
    }

    /// Processes one frame. Never fails: problems show in the record's `note`,
    /// and missing or invalid data never yields LAND.
    pub fn step(&mut self, input: FrameInput<'_>) -> FrameRecord {
        let t0 = Instant::now();
        self.stats.frames += 1;
        if self.cfg.run.stills.is_stills() {
            // An independent image: nothing seen before may place the runway.
            self.reset_vision();
        }
        if let Some(prev) = self.last_time {
            let dt = input.time_s - prev;
            if dt.is_finite() && dt > 0.0 && dt < 10.0 {
                self.frame_dt = Some(match self.frame_dt {
                    Some(d) => 0.9 * d + 0.1 * dt,
                    None => dt,
                });
            }
        }
        if input.time_s.is_finite() {
            self.last_time = Some(input.time_s);
        }
        let mut rec = FrameRecord {
            frame: input.index,
            time_s: input.time_s,
            active: false,
            detected: false,
            bbox: None,
            corners: None,
            source: Source::None,
            ms: 0.0,
            counter: self.engine.counter(),
            decision: Decision::Standby,
            reference: None,
            inliers: None,
            matches: None,
            confidence: 0.0,
            distance_m: -1.0,
            height_m: None,
            static_point: self.camera.static_point,
            flight_path_point: None,
            gate_passed: self.engine.frozen().is_some(),
            pose: None,
            note: None,
        };

        // 1. Telemetry: activation and gaps.
        let mut gap: Option<StaleAction> = None;
        let mut sample: Option<TelemetrySample> = None;
        let active = match self.cfg.telemetry.mode {
            TelemetryMode::Ignore => true,
            mode => {
                let valid = input.telemetry.filter(|s| {
                    s.lat_deg.is_finite()
                        && s.lon_deg.is_finite()
                        && s.alt_m.is_finite()
                        && s.heading_deg.is_finite()
                        && s.time_s.is_finite()
                        && input.time_s - s.time_s <= self.cfg.telemetry.timeout_s
                        && s.time_s - input.time_s <= self.cfg.telemetry.timeout_s
                });
                if input.telemetry.is_some() {
                    self.seen_telemetry = true;
                }
                match valid {
                    Some(s) => {
                        sample = Some(s);
                        s.landing_active
                    }
                    None if mode == TelemetryMode::Auto && !self.seen_telemetry => true,
                    None => {
                        if self.was_active {
                            gap = Some(match self.cfg.telemetry.on_gap {
                                GapAction::Standby => StaleAction::Standby,
                                GapAction::Abort => StaleAction::Abort,
                            });
                            self.stats.telemetry_gaps += 1;
                            rec.note = Some(match input.telemetry {
                                Some(s) => format!(
                                    "telemetry gap: sample at {:.3} s is stale or invalid for frame time {:.3} s",
                                    s.time_s, input.time_s
                                ),
                                None => "telemetry gap: no sample for this frame".into(),
                            });
                            true
                        } else {
                            false
                        }
                    }
                }
            }
        };
        if let (Some(s), Some(r)) = (sample, &self.runway) {
            rec.distance_m = haversine_m(
                s.lat_deg,
                s.lon_deg,
                r.landing_point.lat,
                r.landing_point.lon,
            );
            rec.height_m = Some(s.alt_m - r.landing_point.alt_m);
        }
        if !active {
            if self.was_active {
                self.reset_vision();
            }
            self.was_active = false;
            rec.decision = self.engine.update(&Evidence {
                active: false,
                telemetry_gap: None,
                decode_failure: None,
                bbox: None,
                point: self.camera.static_point,
                fresh_detection: false,
                at_gate: false,
                time_s: input.time_s,
            });
            rec.counter = self.engine.counter();
            rec.ms = t0.elapsed().as_secs_f64() * 1e3;
            return rec;
        }
        if !self.was_active {
            self.reset_vision();
        }
        self.was_active = true;
        self.stats.active_frames += 1;
        rec.active = true;

        // 2. Vision.
        let mut decode_failure = None;
        match input.image {
            None => {
                decode_failure = Some(self.cfg.decision.on_decode_failure);
                self.stats.decode_failures += 1;
                rec.note = Some(format!("frame {} failed to decode; skipped", input.index));
            }
            Some(img) if img.dimensions() != (self.camera.width, self.camera.height) => {
                decode_failure = Some(self.cfg.decision.on_decode_failure);
                self.stats.decode_failures += 1;
                rec.note = Some(format!(
                    "frame {} is {}x{} but camera.json says {}x{}; skipped",
                    input.index,
                    img.width(),
                    img.height(),
                    self.camera.width,
                    self.camera.height
                ));
            }
            Some(img) => {
                self.vision(img, input.time_s, sample.as_ref(), &mut rec);
                // The plane track checks itself against the ground's motion
                // every frame; a box tracker follows whatever looks most like
                // its template, so only its track is tested.
                if !self.cfg.run.stills.is_stills() && self.plane.is_none() {
                    self.glimpse = rec.bbox.and_then(|b| Glimpse::take(img, &b));
                }
            }
        }

        if let (Source::Detect, Some(p)) = (rec.source, &self.pose) {
            // The plane model's pose (fitted to every inlier, defined even when
            // the runway's near end is behind the camera), else the polygon's.
            rec.pose = match self.frame_pose {
                Some(fp) => p.estimate_from_pose(&glidepath_guidance::CameraPose {
                    rot_wc: fp.rot,
                    centre: fp.centre(),
                }),
                None => rec.corners.and_then(|c| p.estimate(&c, &self.camera)),
            };
        }

        // 3. Decision.
        let point = self.decision_point(sample.as_ref(), &mut rec);
        let fresh_window = self.window(self.cfg.decision.fresh_detection_s, 1.0);
        let fresh = [self.last_detection_t, self.last_confirmed_t]
            .iter()
            .flatten()
            .any(|t| input.time_s - t <= fresh_window);
        let at_gate = self.at_gate(&rec);
        rec.decision = self.engine.update(&Evidence {
            active: true,
            telemetry_gap: gap,
            decode_failure,
            bbox: if decode_failure.is_some() {
                None
            } else {
                rec.bbox
            },
            point,
            fresh_detection: fresh && decode_failure.is_none(),
            at_gate,
            time_s: input.time_s,
        });
        rec.counter = self.engine.counter();
        rec.gate_passed = self.engine.frozen().is_some();
        rec.ms = t0.elapsed().as_secs_f64() * 1e3;
        rec
    }

    /// A time window of at least `seconds`, and never shorter than `periods`
    /// refinement periods at the observed frame rate (so that a slow camera does
    /// not make every detection stale before the next scheduled refinement).
    fn window(&self, seconds: f64, periods: f64) -> f64 {
        let refine = self.frame_dt.unwrap_or(0.0) * (self.cfg.track.refine_every as f64 + 1.0);
        seconds.max(periods * refine)
    }

    fn at_gate(&self, rec: &FrameRecord) -> bool {
        let d = &self.cfg.decision;
        let by_height =
            d.gate_height_m >= 0.0 && rec.height_m.is_some_and(|h| h <= d.gate_height_m);
        let by_dist = d.gate_distance_m >= 0.0
            && rec.distance_m >= 0.0
            && rec.distance_m <= d.gate_distance_m;
        by_height || by_dist
    }

    /// The point tested against the box: the static point (paper), or the
    /// flight-path point corrected for crab (default, with track and heading).
    fn decision_point(&self, sample: Option<&TelemetrySample>, rec: &mut FrameRecord) -> [f64; 2] {
        let sp = self.camera.static_point;
        if self.cfg.decision.mode == DecisionMode::Paper || !self.cfg.decision.crab_correction {
            return sp;
        }
        let Some(fp) = flight_path_point(&self.camera, self.cfg.decision.max_crab_deg, sample)
        else {
            return sp;
        };
        rec.flight_path_point = Some(fp);
        fp
    }

    fn vision(
        &mut self,
        img: &RgbImage,
        time_s: f64,
        sample: Option<&TelemetrySample>,
        rec: &mut FrameRecord,
    ) {
        let (w, h) = (img.width() as f64, img.height() as f64);
        self.frame_pose = None;
        // Drop a box track that no detection has confirmed for too long. (A
        // plane track checks itself on every frame against the frame its
        // detection established and ends when its corners stop agreeing.)
        let max_age = self.window(self.cfg.track.max_age_s, 2.0);
        // The ground ahead grows about the point the aircraft moves towards.
        let focus = flight_path_point(&self.camera, self.cfg.decision.max_crab_deg, sample)
            .unwrap_or(self.camera.static_point);
        if let Some(t) = self.last_detection_t {
            if time_s - t > max_age && self.tracker.is_some() {
                self.tracker = None;
                rec.note = Some("track dropped: no confirming detection".into());
            }
        }
        if self
            .keyframe
            .as_ref()
            .is_some_and(|k| (time_s - k.time_s).is_nan() || time_s - k.time_s > max_age)
        {
            self.keyframe = None;
        }
        // a. Track: the plane track when there is one, else the box tracker.
        let mut tracked: Option<(BBox, f64)> = None;
        // The polygon the plane track carries (None inside: partly beneath the camera).
        let mut plane_poly: Option<Option<Quad>> = None;
        if let Some(pt) = self.plane_track.as_mut() {
            let step = pt.follow(img);
            let map = step.as_ref().map(|s| (s.h, s.w_sign));
            let placed = step.as_ref().and_then(|s| {
                let (corners, bbox) = match self.plane_corners {
                    Some((q, true)) => {
                        // The checks a detection's polygon passes hold for a
                        // tracked one too: the far end in front of the camera
                        // and the near end below it (a degenerate map flips it).
                        if near_below_far(&s.h, &q, s.w_sign) != Some(true) {
                            return None;
                        }
                        let (_, mapped, all_in_front) = map_polygon(&s.h, &q, s.w_sign)?;
                        let bbox = visible_bbox(&mapped, w, h)?;
                        let corners =
                            all_in_front.then(|| [mapped[0], mapped[1], mapped[2], mapped[3]]);
                        (corners, bbox)
                    }
                    _ => (None, s.bbox),
                };
                (bbox_area(&bbox) >= self.cfg.detect.min_area_px)
                    .then(|| (bbox, plane_confidence(s), corners))
            });
            match (placed, map) {
                (Some((b, c, q)), Some((hm, sign))) => {
                    tracked = Some((b, c));
                    plane_poly = Some(q);
                    self.plane_motion = self
                        .plane_last
                        .and_then(|(prev, _)| inverse(&prev))
                        .map(|inv| compose(&hm, &inv));
                    self.plane_last = Some((hm, sign));
                    self.plane_att = [self.plane_att[1], sample.and_then(attitude)];
                }
                _ => {
                    self.plane_track = None;
                    self.stats.tracker_losses += 1;
                    // Lost at a side of the frame: coast (see [`Coast`]).
                    let at_side = self.last_box.is_some_and(|b| {
                        b[0] <= 1.0 || b[1] <= 1.0 || b[2] >= w - 1.0 || b[3] >= h - 1.0
                    });
                    let rotation_out = match self.plane_att {
                        [Some(a), Some(b)] => self.plane_motion.and_then(|m| {
                            let r = inverse(&camera_rotation(&self.camera, &a, &b))?;
                            Some((b, compose(&r, &m)))
                        }),
                        _ => None,
                    };
                    self.coast = match (self.plane_last, self.plane_motion) {
                        (Some((hm, sign)), Some(motion)) if at_side => Some(Coast {
                            h: hm,
                            w_sign: sign,
                            motion,
                            since_s: time_s,
                            attitude: rotation_out,
                        }),
                        _ => None,
                    };
                    self.plane_last = None;
                    self.plane_motion = None;
                    self.plane_att = [None, None];
                }
            }
        } else if let Some(tr) = self.tracker.as_mut() {
            let s = self.tracker_scale;
            let out = if s > 1 {
                tr.update(&downscale_rgb(img, s))
            } else {
                tr.update(img)
            };
            match out {
                Ok(o) if !o.lost => {
                    let f = s as f64;
                    let mut b = [
                        o.rect.x as f64 * f,
                        o.rect.y as f64 * f,
                        (o.rect.x + o.rect.w) as f64 * f,
                        (o.rect.y + o.rect.h) as f64 * f,
                    ];
                    // The tracker's template keeps the runway's size at the last
                    // detection; give the box the growth the detections predict.
                    if let (Some(g), Some(db), Some(t)) =
                        (self.growth, self.det_box, self.last_detection_t)
                    {
                        let predicted = (g * (time_s - t)).exp().clamp(0.5, 2.0);
                        let tracked = (bbox_area(&b) / bbox_area(&db).max(1e-9)).sqrt();
                        if tracked > 0.0 {
                            b = expand_about(&b, focus, predicted / tracked);
                        }
                    }
                    let clipped = [b[0].max(0.0), b[1].max(0.0), b[2].min(w), b[3].min(h)];
                    if bbox_area(&clipped) >= self.cfg.detect.min_area_px {
                        if !self.view_jumped(img, &clipped, rec) {
                            tracked = Some((clipped, track_confidence(o.confidence)));
                        }
                    } else {
                        self.tracker = None;
                        self.stats.tracker_losses += 1;
                    }
                }
                _ => {
                    self.tracker = None;
                    self.stats.tracker_losses += 1;
                }
            }
        }
        let mut coasting = false;
        if tracked.is_none() {
            if let (Some(c), Some((q, true))) = (self.coast.as_mut(), self.plane_corners) {
                let step = match (c.attitude, sample.and_then(attitude)) {
                    (Some((a, residual)), Some(b)) => {
                        c.attitude = Some((b, residual));
                        compose(&camera_rotation(&self.camera, &a, &b), &residual)
                    }
                    // Without telemetry (or once it is lost): the last motion.
                    _ => {
                        c.attitude = None;
                        c.motion
                    }
                };
                c.h = compose(&step, &c.h);
                // The visible part of the runway the map puts in the frame.
                let (sign, min_area) = (c.w_sign, self.cfg.detect.min_area_px);
                let place = |hm: &M3| {
                    map_polygon(hm, &q, sign)
                        .and_then(|(_, mapped, _)| visible_bbox(&mapped, w, h))
                        .filter(|b| bbox_area(b) >= min_area)
                };
                let visible = place(&c.h);
                // The edge lights put the prediction back across the runway.
                let fix = match (visible, &self.plane, self.cfg.detect.lights) {
                    (Some(b), Some(geo), true) if self.plane_metric => {
                        let roi = grow(b, 0.1, w, h);
                        let lamp = self.cfg.detect.lamp_height_m;
                        edges_lit(img, roi, &c.h, c.w_sign, &geo.lens, &geo.model, lamp)
                            .ok()
                            .and_then(|t| inverse(&to_m3(&t)))
                    }
                    _ => None,
                };
                let lit = fix.is_some();
                let visible = match fix {
                    Some(t_inv) => {
                        c.h = compose(&c.h, &t_inv);
                        c.since_s = time_s;
                        place(&c.h)
                    }
                    None => visible,
                };
                match visible.filter(|_| time_s - c.since_s <= max_age) {
                    Some(b) => {
                        tracked = Some((b, 0.0));
                        coasting = true;
                        rec.note = Some(if lit {
                            "plane track lost at the frame's side; coasting, moved across onto the edge lights".into()
                        } else {
                            "plane track lost at the frame's side; coasting on its last motion"
                                .into()
                        });
                    }
                    None => self.coast = None,
                }
            } else {
                self.coast = None;
            }
        }
        // A runway that overflows the bottom of the frame is under the aircraft,
        // not gone, when the tracker loses it (its template has left the image):
        // coast on the previous box with the predicted growth until a detection
        // confirms it or the track's age runs out.
        if tracked.is_none() && !self.last_view_box {
            if let (Some(lb), Some(g), Some(t)) =
                (self.last_box, self.growth, self.last_detection_t)
            {
                if lb[3] >= h - 1.0 && time_s - t <= max_age {
                    let k = (g * self.frame_dt.unwrap_or(0.0)).exp().clamp(1.0, 2.0);
                    let b = expand_about(&lb, focus, k);
                    let clipped = [b[0].max(0.0), b[1].max(0.0), b[2].min(w), b[3].min(h)];
                    // A box grown off the frame has nothing left to coast on
                    // (and clipping it would turn it inside out).
                    if bbox_area(&clipped) >= self.cfg.detect.min_area_px {
                        tracked = Some((clipped, 0.0));
                        rec.note = Some(
                            "tracker lost a runway overflowing the frame; coasting on the predicted box"
                                .into(),
                        );
                    }
                }
            }
        }
        self.frames_since_detect = self.frames_since_detect.saturating_add(1);
        // A box tracker's template goes stale as the runway grows; the plane
        // track follows the growth itself.
        let grown = match (tracked, self.det_box) {
            (Some((tb, _)), Some(db)) if plane_poly.is_none() => {
                scale_changed(&db, &tb, self.cfg.track.refine_on_scale)
            }
            _ => false,
        } || self.pose_scale_change(time_s).is_some_and(|k| {
            // The plane track follows the growth itself; its keyframe's SIFT
            // features match across more of it than a box tracker's template.
            let limit = if plane_poly.is_some() {
                self.cfg.track.planar_refine_on_scale
            } else {
                self.cfg.track.refine_on_scale
            };
            limit > 1.0 && (k > limit || k < 1.0 / limit)
        });
        let need_detect = tracked.is_none()
            || coasting
            || self.frames_since_detect >= self.cfg.track.refine_every
            || (self.tracker.is_none() && self.plane_track.is_none())
            || grown;

        if need_detect {
            self.stats.detect_runs += 1;
            // No track, plane track or coast placed the runway: an
            // acquisition, the only search that pools (see [`PoolFrame`]).
            let acquire_t = tracked.is_none().then_some(time_s);
            // Region of interest around the predicted runway while the track is good.
            let roi = match (tracked, self.cfg.detect.roi_margin > 0.0) {
                (Some((b, _)), true) => Some(grow(b, self.roi_margin(), w, h)),
                _ => None,
            };
            // A large tracked runway needs no doubled octave (`sift.upsample_track_below_px`).
            let limit = self.cfg.sift.upsample_track_below_px as f64;
            let native = roi.is_some()
                && limit > 0.0
                && tracked.is_some_and(|(b, _)| {
                    // A runway cut by one side of the frame is partly out of
                    // view, with fewer features: it keeps the doubled octave.
                    let cut = (b[0] <= 1.0) != (b[2] >= w - 1.0);
                    (b[2] - b[0]).max(b[3] - b[1]) >= limit && !cut
                });
            let mut result = self.detect(img, roi, sample, native, acquire_t);
            // (A region that was the whole frame already gave its answer,
            // unless it skipped the doubled octave.)
            // A confirmation alone (see `Detection::confirm_only`) still lets
            // the whole frame place the runway.
            let placed = result.as_ref().is_ok_and(|d| !d.confirm_only);
            if !placed && (native || roi.is_some_and(|r| r != [0.0, 0.0, w, h])) {
                // The track may have drifted off the runway: search the whole frame.
                match self.detect(img, None, sample, false, acquire_t) {
                    Ok(d) if !d.confirm_only || result.is_err() => result = Ok(d),
                    Err(e) if result.is_err() => result = Err(e),
                    _ => {}
                }
            }
            // A detection that contradicts a live track must be well supported to
            // replace it: a few inliers clustered on one part of the runway give a
            // plausible-looking but wrong outline more often than the track jumps.
            // The prior is the tracked box, or the box reported on the previous
            // frame when the tracker has just lost the runway.
            let prior = tracked
                .map(|(b, _)| b)
                .or(self.last_box.filter(|_| !self.last_view_box));
            // A plane track is backed by many more agreeing points than a box
            // track, so it takes twice the support to overrule.
            let override_inliers = if plane_poly.is_some() {
                2 * self.cfg.track.override_inliers
            } else {
                self.cfg.track.override_inliers
            };
            // A coasted box is a prediction, not a track: it overrules nothing.
            // Two detection attempts in a row that disagree with a box track but
            // agree with each other overrule it: a chance outline seldom repeats,
            // a drifted track keeps disagreeing with the runway. A plane track
            // drifts far less, and two detections chained from one keyframe
            // share that keyframe's error, so they agree by design: against a
            // plane track only two matched to the library count (measured: a
            // plane track 0.3 IoU off the runway in fog refused fifteen library
            // detections of 11-20 inliers in a row, and the approach ended ABORT).
            let refused_before = self.refused.take();
            if let (Ok(d), Some(tb), false) = (&result, prior, coasting) {
                let agree = iou(&tb, &d.bbox);
                let library = d.chain == 0 && !d.lights;
                if agree < self.cfg.track.min_iou && d.strength < override_inliers {
                    let min_iou = self.cfg.track.min_iou;
                    match refused_before {
                        Some((before, from_library))
                            if (plane_poly.is_none() || (library && from_library))
                                && corroborates(before, (d.bbox, tb), min_iou) =>
                        {
                            rec.note = Some(format!(
                                "detection with {} inliers disagrees with the track (IoU {agree:.2}) as the previous one did, and agrees with it; replaced the track",
                                d.inliers
                            ));
                        }
                        _ => {
                            self.stats.rejected += 1;
                            self.refused = Some(((d.bbox, tb), library));
                            result = Err(format!(
                                "detection with {} inliers ({} before guided matching) disagrees with the track (IoU {agree:.2}); kept the track",
                                d.inliers, d.strength
                            ));
                        }
                    }
                }
            }
            if let Ok(d) = &result {
                let agrees = prior.is_some_and(|tb| iou(&tb, &d.bbox) >= self.cfg.track.min_iou);
                if d.confirm_only && !(agrees && tracked.is_some() && !coasting) {
                    result = Err(format!(
                        "a keyframe chained from the runway's lights ({} inliers) does not confirm a track",
                        d.inliers
                    ));
                }
            }
            match result {
                Ok(mut d) => {
                    self.stats.detections += 1;
                    if d.chain > 0 {
                        self.stats.keyframe_detections += 1;
                    }
                    if d.pooled_frames > 1 {
                        self.stats.pooled_detections += 1;
                    }
                    // A confirmation places nothing, its pose included.
                    self.frame_pose = d.pose.filter(|_| !d.confirm_only);
                    if let Some((points, descriptors, groups)) = d.frame_features.take() {
                        // With the plane model the keyframe's keypoints go on the
                        // ground through its own pose.
                        let ground = match (&self.plane, d.pose) {
                            (Some(geo), Some(pose)) => Some(
                                points
                                    .iter()
                                    .map(|&p| {
                                        let (g, _) = pose.back_project(geo.normalised(p)?)?;
                                        (g[0].hypot(g[1]) <= MAX_GROUND_M).then_some(g)
                                    })
                                    .collect(),
                            ),
                            _ => None,
                        };
                        let (corners, has_corners) = self.polygon_space(&d);
                        self.keyframe = Some(Keyframe {
                            points,
                            descriptors,
                            groups,
                            h: d.h,
                            w_sign: d.w_sign,
                            corners,
                            has_corners,
                            lib_index: d.lib_index,
                            chain: d.chain,
                            time_s,
                            from_lights: d.lights
                                || (d.chain > 0
                                    && self.keyframe.as_ref().is_some_and(|k| k.from_lights)),
                            ground,
                        });
                    }
                    if d.confirm_only {
                        // Chained from a keyframe the lights seeded: it agrees
                        // with the track (checked above), which it keeps fresh.
                        // The refinement still has to place the runway.
                        self.last_confirmed_t = Some(time_s);
                        rec.note.get_or_insert(
                            "a keyframe chained from the runway's lights confirms the track".into(),
                        );
                        if let Some((b, c)) = tracked {
                            self.report_track(b, c, plane_poly, rec);
                        }
                    } else {
                        if let Some((tb, _)) = tracked {
                            if iou(&tb, &d.bbox) < self.cfg.track.min_iou {
                                self.stats.disagreements += 1;
                                rec.note.get_or_insert(format!(
                                "tracked box disagreed with detection (IoU {:.2}); tracker restarted",
                                iou(&tb, &d.bbox)
                            ));
                            }
                        }
                        // Growth is measured only along a consistent track.
                        let consistent =
                            prior.is_some_and(|p| iou(&p, &d.bbox) >= self.cfg.track.min_iou);
                        self.growth = match (self.last_detection_t, self.det_box) {
                            (Some(t0), Some(b0))
                                if consistent && time_s > t0 && time_s - t0 <= max_age =>
                            {
                                let (s0, s1) = (bbox_area(&b0).sqrt(), bbox_area(&d.bbox).sqrt());
                                (s0 > 0.0 && s1 > 0.0).then(|| (s1 / s0).ln() / (time_s - t0))
                            }
                            _ => None,
                        };
                        // The camera's velocity between consecutive plane poses.
                        self.pose_velocity = match (self.det_pose, d.pose) {
                            (Some((t0, p0)), Some(p1))
                                if consistent && time_s > t0 && time_s - t0 <= max_age =>
                            {
                                Some((p1.centre() - p0.centre()) / (time_s - t0))
                                    .filter(|v| v.iter().all(|x| x.is_finite()))
                            }
                            _ => None,
                        };
                        self.det_pose = d.pose.map(|p| (time_s, p));
                        // A weak detection that agrees with a live plane track confirms
                        // it; restarting from the weaker polygon would lose precision.
                        let confirms_plane = plane_poly.is_some()
                            && (d.strength < self.cfg.track.planar_min_inliers || d.lights)
                            && tracked
                                .is_some_and(|(tb, _)| iou(&tb, &d.bbox) >= self.cfg.track.min_iou);
                        if d.verified.is_some() {
                            self.drop_track();
                            self.view_box = true;
                        } else if !confirms_plane {
                            self.restart_tracker(img, &d);
                        }
                        self.frames_since_detect = 0;
                        self.last_detection_t = Some(time_s);
                        if !d.lights {
                            self.last_ref = Some(d.lib_index);
                        } else if rec.note.is_none() {
                            rec.note = Some("runway found from its lights".into());
                        }
                        if let Some((s, how)) = d.verified {
                            rec.note.get_or_insert(confirmed_note(how, &d, &s));
                        }
                        if d.pooled_frames > 1 {
                            rec.note.get_or_insert(format!(
                                "runway found from the matches of {} frames pooled ({} inliers, {} from this frame)",
                                d.pooled_frames, d.inliers, d.strength
                            ));
                        }
                        self.det_box = Some(d.bbox);
                        self.det_corners = d.corners;
                        rec.detected = true;
                        rec.bbox = Some(d.bbox);
                        rec.corners = d.corners;
                        rec.source = Source::Detect;
                        rec.reference = d.reference;
                        rec.inliers = Some(d.inliers);
                        rec.matches = Some(d.matches);
                        rec.confidence = if d.matches > 0 {
                            d.inliers as f64 / d.matches as f64
                        } else {
                            0.0
                        };
                    }
                }
                Err(why) => {
                    if rec.note.is_none() {
                        rec.note = Some(format!("detection failed: {why}"));
                    }
                    if tracked.is_none() {
                        // Without a box for a while the reference subset is no longer trusted.
                        self.last_ref = None;
                    }
                    if let Some((b, c)) = tracked {
                        self.report_track(b, c, plane_poly, rec);
                    }
                }
            }
        } else if let Some((b, c)) = tracked {
            self.report_track(b, c, plane_poly, rec);
        }
        self.last_box = rec.bbox;
        self.last_corners = rec.corners;
        self.last_view_box = std::mem::take(&mut self.view_box);
    }

    /// With the plane model: how much larger the ground near the aircraft looks
    /// now than at the last detection, predicted from the last two detections'
    /// poses (constant velocity, the last rotation). The point is the ground
    /// seen halfway between the image centre and the bottom edge, the runway's
    /// near part at close range; its image scale goes as 1/depth. A tracker's
    /// box cannot show this growth once the runway overflows the frame, but the
    /// last detection's frame (the template, the keyframe) goes stale all the
    /// same, fastest at close range.
    fn pose_scale_change(&self, time_s: f64) -> Option<f64> {
        let ((t1, p1), v, geo) = (self.det_pose?, self.pose_velocity?, self.plane.as_ref()?);
        let dt = time_s - t1;
        if !(dt.is_finite() && dt >= 0.0) {
            return None;
        }
        let y = (self.camera.height as f64 - geo.lens.cy) / (2.0 * geo.lens.fy);
        p1.scale_change_at([0.0, y], &(v * dt))
    }

    /// The margin around the tracked box for the region of interest: at least
    /// `detect.roi_margin`, and enough that the region holds as much context
    /// around the runway as the last winning reference image does around its
    /// runway polygon (the matches come from that context, not only the runway).
    fn roi_margin(&self) -> f64 {
        let base = self.cfg.detect.roi_margin;
        let Some(r) = self.last_ref.and_then(|i| self.lib.references.get(i)) else {
            return base;
        };
        if !r.has_corners {
            return base;
        }
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for p in r.corners.iter() {
            x0 = x0.min(p[0]);
            y0 = y0.min(p[1]);
            x1 = x1.max(p[0]);
            y1 = y1.max(p[1]);
        }
        let (pw, ph) = (x1 - x0, y1 - y0);
        if !(pw > 1.0 && ph > 1.0) {
            return base;
        }
        let ratio = (r.width as f64 / pw).max(r.height as f64 / ph);
        // Cap so that a tiny polygon in a wide reference does not mean the whole frame.
        base.max(((ratio - 1.0) / 2.0).min(4.0))
    }

    /// Reports a tracked frame. `plane_poly` is the plane track's polygon
    /// (`Some(None)`: the plane track placed the runway but its polygon passes
    /// beneath the camera); without a plane track the last detected polygon is
    /// moved with the box.
    fn report_track(
        &self,
        b: BBox,
        conf: f64,
        plane_poly: Option<Option<Quad>>,
        rec: &mut FrameRecord,
    ) {
        rec.detected = true;
        rec.bbox = Some(b);
        rec.source = Source::Track;
        rec.confidence = conf;
        if let Some(q) = plane_poly {
            rec.corners = q;
            return;
        }
        // Move the last detected polygon with the box (translation and scale).
        if let (Some(db), Some(dc)) = (self.det_box, self.det_corners) {
            let (sx, sy) = (
                (b[2] - b[0]) / (db[2] - db[0]).max(1e-9),
                (b[3] - b[1]) / (db[3] - db[1]).max(1e-9),
            );
            let mut c = dc;
            for p in c.iter_mut() {
                p[0] = b[0] + (p[0] - db[0]) * sx;
                p[1] = b[1] + (p[1] - db[1]) * sy;
            }
            rec.corners = Some(c);
        }
    }

    /// The runway polygon in the space `d.h` maps from, and whether it is the
    /// runway's: the runway rectangle on the ground for the plane model, else
    /// the library reference's polygon.
    fn polygon_space(&self, d: &Detection) -> (Quad, bool) {
        match (&self.plane, d.pose) {
            (Some(geo), Some(_)) => (geo.model.corners, true),
            _ => {
                let r = &self.lib.references[d.lib_index];
                (r.corners, r.has_corners)
            }
        }
    }

    /// Whether the box tracker's new box `tracked` shows other content than
    /// the region around the last frame's box (see [`crate::continuity`]): a
    /// cut, a gap of seconds or a camera restart. Then nothing is inherited
    /// and the frame is searched afresh.
    fn view_jumped(&mut self, img: &RgbImage, tracked: &BBox, rec: &mut FrameRecord) -> bool {
        let Some(g) = self.glimpse.take() else {
            return false;
        };
        let (c, stayed) = (g.continuity(img, tracked), g.stayed(img));
        if c >= MIN_CONTINUITY && stayed >= MIN_STAYED {
            return false;
        }
        self.reset_vision();
        self.stats.content_jumps += 1;
        rec.note = Some(format!(
            "the view jumped (correlation {c:.2} around the tracked box, {stayed:.2} where the runway was, \
             with the last frame that showed it); searching afresh"
        ));
        true
    }

    /// No track: neither the plane track nor the box tracker, nor a coast.
    fn drop_track(&mut self) {
        self.plane_track = None;
        self.plane_last = None;
        self.plane_motion = None;
        self.plane_att = [None, None];
        self.coast = None;
        self.tracker = None;
    }

    /// Starts tracking from a detection: the plane track when enabled, the
    /// detection is well supported and the ground has corners to follow, else
    /// the box tracker.
    fn restart_tracker(&mut self, img: &RgbImage, d: &Detection) {
        let b = &d.bbox;
        self.drop_track();
        // The plane track carries the detection's polygon exactly, errors
        // included; a weakly supported detection starts the box tracker, which
        // re-centres on the runway's appearance, until a strong one arrives.
        if self.cfg.track.planar
            && self.cfg.track.tracker != TrackerChoice::None
            && d.strength >= self.cfg.track.planar_min_inliers
        {
            self.plane_track =
                PlaneTrack::start(img, b, d.h, d.w_sign, self.cfg.track.planar_max_px);
            if self.plane_track.is_some() {
                self.plane_corners = Some(self.polygon_space(d));
                self.plane_metric = self.plane.is_some() && d.pose.is_some();
                self.tracker = None;
                return;
            }
        }
        // A sliver of runway at the frame's side has no appearance to follow
        // (with a survey the coast on the plane's motion carries it out).
        if self.plane.is_none() && (b[2] - b[0]).min(b[3] - b[1]) < MIN_TRACK_PX {
            self.tracker = None;
            return;
        }
        let Some(mut tr) = make_tracker(self.cfg.track.tracker) else {
            self.tracker = None;
            return;
        };
        let longer = (b[2] - b[0]).max(b[3] - b[1]);
        let s = ((longer / self.cfg.track.max_box_px as f64).floor() as u32).clamp(1, 8);
        let f = s as f64;
        let rect = Rect {
            x: (b[0] / f) as f32,
            y: (b[1] / f) as f32,
            w: ((b[2] - b[0]) / f) as f32,
            h: ((b[3] - b[1]) / f) as f32,
        };
        let ok = if s > 1 {
            tr.init(&downscale_rgb(img, s), rect)
        } else {
            tr.init(img, rect)
        };
        if ok.is_ok() {
            self.tracker = Some(tr);
            self.tracker_scale = s;
        } else {
            self.tracker = None;
        }
    }

    /// SIFT on the frame (or the region), match every candidate reference, the
    /// reference with the most good matches wins, RANSAC homography, sanity checks.
    /// `acquire_t`: the frame's time when no track placed the runway on it, so
    /// that a full-frame search may pool its matches (see [`PoolFrame`]).
    fn detect(
        &mut self,
        img: &RgbImage,
        roi: Option<BBox>,
        sample: Option<&TelemetrySample>,
        native: bool,
        acquire_t: Option<f64>,
    ) -> Result<Detection, String> {
        let (why, mut unmatched) = match self.detect_sift(img, roi, sample, native, acquire_t) {
            Ok(d) => {
                self.pool.clear();
                return Ok(d);
            }
            Err(miss) => miss,
        };
        let pool = unmatched
            .as_mut()
            .and_then(|u| Some((u.pool.take()?, u.factor, u.size)));
        let mut weak = unmatched
            .as_mut()
            .map(|u| std::mem::take(&mut u.weak))
            .unwrap_or_default();
        let perspective = unmatched.as_mut().and_then(|u| u.perspective.take());
        let result = if self.cfg.detect.lights {
            self.detect_after_sift(img, roi, sample, why, &mut unmatched)
        } else {
            Err(why)
        };
        // Last: this frame's matches pooled with those of the last searches
        // that found nothing (see [`PoolFrame`]); the lights place the runway
        // better when they see it.
        let result = match (result, pool) {
            (Err(why), Some((now, factor, (w, h)))) => {
                let pooled = match self.detect_pooled(&now, factor, w, h, sample, &mut weak) {
                    Some(Ok(mut d)) => {
                        if self.cfg.detect.keyframe_max_chain > 0 {
                            d.frame_features = unmatched
                                .map(|u| (u.frame.pixels, u.frame.descriptors, u.frame.groups));
                        }
                        Ok(d)
                    }
                    Some(Err(e)) => Err(format!("{why}; pooled: {e}")),
                    None => Err(why),
                };
                if pooled.is_err() {
                    let (t, keep) = (now.time_s, self.cfg.detect.pool_frames);
                    // A second search of the same frame replaces the first.
                    self.pool.retain(|p| p.time_s < t);
                    self.pool.push(now);
                    let extra = self.pool.len().saturating_sub(keep);
                    self.pool.drain(..extra);
                }
                pooled
            }
            (result, _) => result,
        };
        // Last of all, for a runway not yet found: a weak pose the pixels
        // confirm (see [`crate::verify`]).
        let acquiring = acquire_t.is_some() && roi.is_none();
        let mut band = None;
        let result = match result {
            Err(why) if acquiring && !weak.is_empty() => {
                let band = band.get_or_insert_with(|| band_passed(img));
                self.verify_weak(band, weak)
                    .map_err(|e| format!("{why}; {e}"))
            }
            result => result,
        };
        // And the view the telemetry predicts.
        let result = match result {
            Err(why) if acquiring && self.cfg.detect.predicted_search > 0.0 => {
                let band = band.get_or_insert_with(|| band_passed(img));
                self.detect_predicted(band, sample)
                    .map_err(|e| format!("{why}; predicted view: {e}"))
            }
            result => result,
        };
        // Without a survey: the references' pictures searched for in the
        // whole frame (see [`crate::search`]).
        let result = match result {
            Err(why)
                if acquiring && self.plane.is_none() && self.cfg.detect.search_min_ncc > 0.0 =>
            {
                self.detect_searched(img, sample)
                    .map_err(|e| format!("{why}; picture search: {e}"))
            }
            result => result,
        };
        // The last resort: a homography where no similarity fitted.
        let result = match (result, perspective) {
            (Err(_), Some(d)) => Ok(d),
            (result, _) => result,
        };
        // A detection the pixels confirmed is weak evidence: the pool keeps
        // gathering matches until one stands on its own.
        if result.as_ref().is_ok_and(|d| d.verified.is_none()) {
            self.pool.clear();
        }
        result
    }

    /// The weak poses of a search that found nothing, the most inliers first,
    /// checked against the frame's pixels (see [`crate::verify`]): the first
    /// the pixels confirm is the detection.
    fn verify_weak(
        &self,
        band: &BandPassed,
        mut weak: Vec<Detection>,
    ) -> Result<Detection, String> {
        let dc = &self.cfg.detect;
        weak.sort_by(|a, b| {
            b.inliers
                .cmp(&a.inliers)
                .then(a.lib_index.cmp(&b.lib_index))
        });
        // Without a survey the weak fits are similarities, each check a scan
        // of the whole frame: the best few are checked.
        if self.plane.is_none() {
            weak.truncate(WEAK_SIMILARITY_CHECKS);
        }
        let mut why = Vec::new();
        for mut d in weak {
            let r = &self.lib.references[d.lib_index];
            let name = format!("reference {} ({} inliers)", r.index, d.inliers);
            let sup = match &self.plane {
                Some(geo) => {
                    let (Some(pose), Some(Some(map))) = (d.pose, geo.planes.get(d.lib_index))
                    else {
                        continue;
                    };
                    let to_reference = |x: f64, y: f64| {
                        let (g, _) = pose.back_project(geo.normalised([x, y])?)?;
                        map.to_pixel(&geo.lens, g).map(|q| (q[0], q[1]))
                    };
                    crate::verify::support(band, &r.image, to_reference, d.bbox, POSE_SLACK_PX)
                }
                None => {
                    let Some(back) = inverse(&d.h) else {
                        continue;
                    };
                    let to_reference = |x: f64, y: f64| {
                        apply_homography(&back, [x, y])
                            .filter(|(_, wv)| *wv > 0.0)
                            .map(|(q, _)| (q[0], q[1]))
                    };
                    crate::verify::support(band, &r.image, to_reference, d.bbox, POSE_SLACK_PX)
                }
            };
            match sup {
                Some(s)
                    if s.at_pose >= dc.photo_min_ncc
                        && s.at_pose >= dc.photo_min_ratio * s.elsewhere =>
                {
                    d.verified = Some((s, Confirmed::WeakFit));
                    return Ok(d);
                }
                Some(s) => why.push(format!(
                    "{name}: the pixels do not confirm it (correlation {:.2}, {:.2} elsewhere)",
                    s.at_pose, s.elsewhere
                )),
                None => why.push(format!("{name}: too little of it to check")),
            }
        }
        Err(format!("weak poses: {}", why.join(", ")))
    }

    /// The runway placed by the best correlation of a reference's picture
    /// with the whole frame (see [`crate::search`]), when it stands out.
    fn detect_searched(
        &mut self,
        img: &RgbImage,
        sample: Option<&TelemetrySample>,
    ) -> Result<Detection, String> {
        let (w, h) = img.dimensions();
        if !self.search.as_ref().is_some_and(|t| t.fit(w, h)) {
            let refs: Vec<SearchReference<'_>> = self
                .lib
                .references
                .iter()
                .map(|r| SearchReference {
                    image: &r.image,
                    runway: quad_bbox(&r.corners),
                })
                .collect();
            self.search = Some(Templates::new(&refs, w, h));
        }
        if self.cfg.threads > 1 && self.search_pool.is_none() {
            // Without a pool (the threads could not start) the search runs on
            // this thread, with the same result.
            self.search_pool = rayon::ThreadPoolBuilder::new()
                .num_threads(self.cfg.threads)
                .build()
                .ok();
        }
        let templates = self.search.as_ref().ok_or("no templates")?;
        let placed = search(img, templates, self.search_pool.as_ref());
        let best = *placed.first().ok_or("no reference fits the frame")?;
        let Some(&p) = standing_out(&placed, self.cfg.detect.search_min_ncc) else {
            if self.cfg.detect.zoom {
                // No picture stands out: SIFT looks closer where the best few
                // put their reference, and a fit there must pass every check.
                for p in worth_a_closer_look(&placed, SEARCH_LOOKS) {
                    let Some(region) = self.zoom_region(p.reference, &p.map, w, h) else {
                        continue;
                    };
                    if let Ok(d) = self.detect_sift(img, Some(region), sample, false, None) {
                        return Ok(d);
                    }
                }
            }
            let b = best.bbox;
            let closer = if self.cfg.detect.zoom {
                ", none fits closer"
            } else {
                ""
            };
            return Err(format!(
                "best: reference {} at [{:.0}, {:.0}, {:.0}, {:.0}], correlation {:.2}, {:.2} elsewhere; none stands out{closer}",
                self.lib.references[best.reference].index, b[0], b[1], b[2], b[3], best.score, best.elsewhere
            ));
        };
        let r = &self.lib.references[p.reference];
        let corners = r
            .corners
            .map(|c| apply_homography(&p.map, c).map_or([f64::NAN; 2], |(q, _)| q));
        let (fw, fh) = (w as f64, h as f64);
        let bbox = visible_bbox(&corners, fw, fh)
            .filter(|_| visible_area(&corners, fw, fh) >= self.cfg.detect.min_area_px)
            .ok_or("the runway it places is not in view")?;
        Ok(Detection {
            corners: Some(corners),
            bbox,
            lib_index: p.reference,
            reference: Some(r.index),
            inliers: 0,
            strength: 0,
            matches: 0,
            chain: 0,
            h: p.map,
            w_sign: 1.0,
            pose: None,
            frame_features: None,
            lights: false,
            confirm_only: false,
            pooled_frames: 1,
            verified: Some((
                Support {
                    at_pose: p.score,
                    elsewhere: p.elsewhere,
                    placements: p.placements,
                    offset: (0, 0),
                },
                Confirmed::PictureSearch,
            )),
        })
    }

    /// The view the telemetry predicts, searched for in the frame (see
    /// `detect.predicted_search`): the references nearest in distance, warped
    /// by the camera pose of the GNSS position and attitude, correlated with
    /// the frame about where that pose puts the runway. The box is moved to
    /// where the pixels put it.
    fn detect_predicted(
        &self,
        band: &BandPassed,
        sample: Option<&TelemetrySample>,
    ) -> Result<Detection, String> {
        let geo = self
            .plane
            .as_ref()
            .ok_or("needs runway.json and detect.plane_pose")?;
        let s = sample.ok_or("no telemetry")?;
        let runway = self.runway.as_ref().ok_or("needs runway.json")?;
        let pose =
            telemetry_pose(&self.camera, runway, s).ok_or("telemetry gives no camera pose")?;
        let dc = &self.cfg.detect;
        let (w, h) = (band.width() as u32, band.height() as u32);
        let predicted = self.fit_from_pose(geo, pose, 0, w, h, sample)?;
        let corners = predicted
            .corners
            .ok_or("part of the runway is behind the camera")?;
        let distance = pose.centre().xy().norm();
        let mut order: Vec<usize> = (0..self.lib.references.len())
            .filter(|&i| matches!(geo.planes.get(i), Some(Some(_))))
            .collect();
        order.sort_by(|&a, &b| {
            let da = (self.lib.references[a].distance_m - distance).abs();
            let db = (self.lib.references[b].distance_m - distance).abs();
            da.total_cmp(&db).then(a.cmp(&b))
        });
        let search = (dc.predicted_search * w as f64).round() as i64;
        let mut why = Vec::new();
        for li in order.into_iter().take(2) {
            let Some(Some(map)) = geo.planes.get(li) else {
                continue;
            };
            let to_reference = |x: f64, y: f64| {
                let (g, _) = pose.back_project(geo.normalised([x, y])?)?;
                map.to_pixel(&geo.lens, g).map(|q| (q[0], q[1]))
            };
            let r = &self.lib.references[li];
            let sup = crate::verify::support(band, &r.image, to_reference, predicted.bbox, search);
            match sup {
                // A best placement at the search's edge is still rising
                // beyond it: the runway is not where the telemetry says.
                Some(sp) if sp.offset.0.abs() >= search || sp.offset.1.abs() >= search => {
                    why.push(format!(
                        "reference {}: the correlation peaks at the edge of the search",
                        r.index
                    ))
                }
                Some(sp)
                    if sp.at_pose >= dc.photo_min_ncc
                        && sp.at_pose >= dc.photo_min_ratio * sp.elsewhere =>
                {
                    // The runway where the pixels put it, and what of it the
                    // frame shows (the truth's measure of a visible runway).
                    let moved =
                        corners.map(|c| [c[0] + sp.offset.0 as f64, c[1] + sp.offset.1 as f64]);
                    let (fw, fh) = (w as f64, h as f64);
                    // Its outline is the telemetry's, some pixels off, so how
                    // much of a runway at the frame's edge is in view is as
                    // uncertain as that outline: only a runway wholly in view
                    // is placed (measured: with the attitude biased by 1-2°, a
                    // sliver the truth does not count was reported).
                    let inside = moved
                        .iter()
                        .all(|p| p[0] >= 0.0 && p[1] >= 0.0 && p[0] <= fw && p[1] <= fh);
                    let area = visible_area(&moved, fw, fh);
                    let bbox =
                        visible_bbox(&moved, fw, fh).filter(|_| inside && area >= dc.min_area_px);
                    let Some(bbox) = bbox else {
                        why.push(format!(
                            "reference {}: the runway is not wholly in view there",
                            r.index
                        ));
                        continue;
                    };
                    return Ok(Detection {
                        corners: None,
                        bbox,
                        lib_index: li,
                        reference: Some(r.index),
                        inliers: 0,
                        strength: 0,
                        matches: 0,
                        chain: 0,
                        h: predicted.h,
                        w_sign: predicted.w_sign,
                        pose: None,
                        frame_features: None,
                        lights: false,
                        confirm_only: false,
                        pooled_frames: 1,
                        verified: Some((sp, Confirmed::PredictedView)),
                    });
                }
                Some(sp) => why.push(format!(
                    "reference {}: correlation {:.2}, {:.2} elsewhere",
                    r.index, sp.at_pose, sp.elsewhere
                )),
                None => why.push(format!("reference {}: too little of it to check", r.index)),
            }
        }
        Err(why.join(", "))
    }

    /// The lights detector when SIFT found no runway, then a keyframe the
    /// lights seeded (see `detect`).
    fn detect_after_sift(
        &mut self,
        img: &RgbImage,
        roi: Option<BBox>,
        sample: Option<&TelemetrySample>,
        why: String,
        unmatched: &mut Option<Box<UnmatchedFrame>>,
    ) -> Result<Detection, String> {
        let why = match self.detect_lights(img, roi, sample) {
            Ok(mut d) => {
                // The frame's own SIFT features become the keyframe: in a light
                // the references do not match, the next frames still match
                // this one.
                if self.cfg.detect.keyframe_max_chain > 0 {
                    d.frame_features = unmatched
                        .take()
                        .map(|u| (u.frame.pixels, u.frame.descriptors, u.frame.groups));
                }
                return Ok(d);
            }
            Err(e) => format!("{why}; lights: {e}"),
        };
        // A keyframe the lights seeded is matched only when the lights fail
        // (they place the runway more exactly than a chain from them).
        let from_lights = self.keyframe.as_ref().is_some_and(|kf| kf.from_lights);
        let Some(u) = unmatched.as_ref().filter(|_| from_lights) else {
            return Err(why);
        };
        let (w, h) = u.size;
        match self.match_keyframe(&u.frame, u.factor, w, h, sample) {
            Some(Ok(mut d)) => {
                if let Some(u) = unmatched.take() {
                    d.frame_features = Some((u.frame.pixels, u.frame.descriptors, u.frame.groups));
                }
                Ok(d)
            }
            Some(Err(e)) => Err(format!("{why}; keyframe: {e}")),
            None => Err(why),
        }
    }

    /// The runway from its lights (see [`crate::lights`]) when SIFT found none:
    /// the camera pose over the plane, with the same checks as a SIFT pose.
    fn detect_lights(
        &self,
        img: &RgbImage,
        roi: Option<BBox>,
        sample: Option<&TelemetrySample>,
    ) -> Result<Detection, String> {
        let geo = self
            .plane
            .as_ref()
            .ok_or("needs runway.json and detect.plane_pose")?;
        let found = detect_lights(
            img,
            roi,
            &geo.lens,
            &geo.model,
            self.cfg.detect.lamp_height_m,
        )?;
        let (w, h) = img.dimensions();
        let fit = self.fit_from_pose(geo, found.pose, found.support, w, h, sample)?;
        Ok(Detection {
            corners: fit.corners,
            bbox: fit.bbox,
            lib_index: self.last_ref.unwrap_or(0),
            reference: None,
            inliers: fit.inliers,
            strength: fit.strength,
            matches: fit.inliers,
            chain: 0,
            h: fit.h,
            w_sign: fit.w_sign,
            pose: fit.pose,
            frame_features: None,
            lights: true,
            confirm_only: false,
            pooled_frames: 1,
            verified: None,
        })
    }

    /// SIFT on the frame (or the region), matched against the references (and
    /// the keyframe); `native` skips the doubled first octave. A miss says why,
    /// with the frame's features when SIFT ran (for the lights detector and a
    /// keyframe seeded by it, see `detect`).
    fn detect_sift(
        &mut self,
        img: &RgbImage,
        roi: Option<BBox>,
        sample: Option<&TelemetrySample>,
        native: bool,
        acquire_t: Option<f64>,
    ) -> Result<Detection, (String, Option<Box<UnmatchedFrame>>)> {
        let dc = &self.cfg.detect;
        let (w, h) = img.dimensions();
        let (x0, y0, x1, y1) = match roi {
            Some(b) => (
                b[0].floor().max(0.0) as u32,
                b[1].floor().max(0.0) as u32,
                (b[2].ceil() as u32).min(w),
                (b[3].ceil() as u32).min(h),
            ),
            None => (0, 0, w, h),
        };
        if x1 <= x0 + 16 || y1 <= y0 + 16 {
            return Err(("region of interest too small".into(), None));
        }
        let limit = if roi.is_some() {
            dc.max_roi_px
        } else {
            dc.max_frame_width
        };
        let longer = if roi.is_some() {
            (x1 - x0).max(y1 - y0)
        } else {
            x1 - x0
        };
        let factor = longer.div_ceil(limit).max(1);
        // SIFT applies `sift.normalize` itself, as it does to the references.
        let gray = gray_crop(img, x0, y0, x1, y1, factor);
        let sift = if !native && gray.width().max(gray.height()) < self.cfg.sift.upsample_below_px {
            &mut self.sift_up
        } else {
            &mut self.sift
        };
        let (feats, groups) = sift
            .detect_and_compute(&gray, None)
            .map_err(|e| (format!("features: {e}"), None))?;
        if feats.keypoints.len() < dc.min_matches {
            return Err((
                format!("only {} keypoints in the frame", feats.keypoints.len()),
                None,
            ));
        }
        let f = factor as f64;
        let dst_all: Vec<[f64; 2]> = feats
            .keypoints
            .iter()
            .map(|k| {
                [
                    (k.x as f64 + 0.5) * f - 0.5 + x0 as f64,
                    (k.y as f64 + 0.5) * f - 0.5 + y0 as f64,
                ]
            })
            .collect();
        let guided = self.plane.is_some() && dc.guided;
        let frame = FramePoints {
            normalised: match &self.plane {
                Some(geo) => dst_all.iter().map(|&p| geo.normalised(p)).collect(),
                None => Vec::new(),
            },
            grid: guided.then(|| FrameGrid::new(&dst_all, dc.guided_radius_px * f)),
            pixels: dst_all,
            descriptors: feats.descriptors,
            groups,
        };

        // Candidate references.
        let n = self.lib.references.len();
        let mut candidates: Vec<usize> = (0..n).collect();
        if let Some(last) = self.last_ref {
            let dl = self.lib.references[last].distance_m;
            let known = dl >= 0.0 && self.lib.references.iter().all(|r| r.distance_m >= 0.0);
            if known && dc.nearest_references < n {
                candidates.sort_by(|&a, &b| {
                    let da = (self.lib.references[a].distance_m - dl).abs();
                    let db = (self.lib.references[b].distance_m - dl).abs();
                    da.total_cmp(&db)
                });
                candidates.truncate(dc.nearest_references);
            }
        }
        let mut scored: Vec<(usize, Vec<glidepath_features::Match>)> = candidates
            .into_iter()
            .map(|i| {
                let r = &self.lib.references[i];
                (
                    i,
                    match_grouped(
                        &r.features.descriptors,
                        r.groups,
                        &frame.descriptors,
                        frame.groups,
                        dc.ratio,
                        false,
                    ),
                )
            })
            .collect();
        // The paper: the reference with the most good matches wins (ties: lower index).
        scored.sort_by(|a, b| b.1.len().cmp(&a.1.len()).then(a.0.cmp(&b.0)));
        let mut why = String::from("no reference matched");
        let mut found: Option<Detection> = None;
        let mut weak: Vec<Detection> = Vec::new();
        // A similarity is cheap to fit and tells a reference at the frame's
        // range from one with more, scattered matches: every reference with
        // enough matches is fitted and the most inliers win (ties: more
        // matches, then the lower index). A homography tries the best two.
        let every = self.plane.is_none() && dc.model == FitModel::Similarity;
        let tries = if every { scored.len() } else { 2 };
        let floor = if every {
            // Fewer may still make a weak fit for the pixels to judge.
            match dc.weak_min_inliers {
                0 => dc.min_runway_inliers,
                weak => dc.min_runway_inliers.min(weak),
            }
        } else {
            dc.min_matches
        };
        for (li, matches) in scored.iter().take(tries) {
            if matches.len() < floor {
                if why == "no reference matched" {
                    why = format!(
                        "best reference has {} good matches (< {})",
                        matches.len(),
                        floor
                    );
                }
                break;
            }
            let mut weak_one = None;
            let target = Target::Library(*li);
            match self.try_target(target, matches, &frame, f, w, h, sample, &mut weak_one) {
                Ok(d) => {
                    if found.as_ref().is_none_or(|b| d.inliers > b.inliers) {
                        found = Some(d);
                    }
                    if !every {
                        break;
                    }
                }
                Err(e) => {
                    self.stats.rejected += 1;
                    why = format!("reference {}: {e}", self.lib.references[*li].index);
                    weak.extend(weak_one);
                }
            }
        }
        let perspective = (every && found.is_none() && roi.is_none())
            .then(|| self.perspective_fit(&scored, &frame, f, w, h, sample))
            .flatten();
        // When no library reference is accepted: the keyframe (see [`Keyframe`]),
        // unless its chain started from the runway's lights while the lights
        // detector is on, which then goes first (see `detect`).
        let lights_first =
            self.cfg.detect.lights && self.keyframe.as_ref().is_some_and(|kf| kf.from_lights);
        if found.is_none() && !lights_first {
            match self.match_keyframe(&frame, f, w, h, sample) {
                Some(Ok(d)) => found = Some(d),
                Some(Err(e)) => why = format!("{why}; keyframe: {e}"),
                None => {}
            }
        }
        // A runway a few pixels across gives few matches: look again, closer,
        // where the best fit puts its reference.
        if every && roi.is_none() && self.cfg.detect.zoom {
            let mut views = self.zoom_candidates(&scored, &frame, f);
            if let Some(d) = &found {
                views.retain(|v| v.0 != d.lib_index);
                views.insert(0, (d.lib_index, d.h));
            }
            let mut closer: Option<Detection> = None;
            for (li, m) in views.into_iter().take(2) {
                let Some(region) = self.zoom_region(li, &m, w, h) else {
                    continue;
                };
                match self.detect_sift(img, Some(region), sample, false, None) {
                    Ok(d) => {
                        if closer.as_ref().is_none_or(|c| d.inliers > c.inliers) {
                            closer = Some(d);
                        }
                    }
                    // Its weak fits go to the photometric check with the frame's.
                    Err((_, Some(u))) => weak.extend(u.weak),
                    Err(_) => {}
                }
            }
            if let Some(d) = closer {
                return Ok(d);
            }
        }
        match found {
            Some(mut d) => {
                if self.cfg.detect.keyframe_max_chain > 0 {
                    d.frame_features = Some((frame.pixels, frame.descriptors, frame.groups));
                }
                Ok(d)
            }
            None => {
                // A full-frame search for a runway not yet found keeps its
                // matches for pooling (see [`PoolFrame`]).
                let pool = acquire_t
                    .filter(|_| roi.is_none() && self.cfg.detect.pool_frames > 0)
                    .and_then(|t| self.pool_frame(t, &scored, &frame, sample));
                Err((
                    why,
                    Some(Box::new(UnmatchedFrame {
                        frame,
                        factor: f,
                        size: (w, h),
                        pool,
                        weak,
                        perspective,
                    })),
                ))
            }
        }
    }

    /// Without a survey, for a frame where no reference fitted as a
    /// similarity: the best-matched two (most good matches) fitted as a
    /// homography, every check of a fit applied (inliers, their share, the
    /// runway's own support, the scale across the runway, the polygon). Near
    /// the runway its picture is a trapezoid that a similarity cannot map;
    /// the homography's extra freedom makes it the last resort, taken only
    /// when the picture search finds nothing either.
    fn perspective_fit(
        &mut self,
        scored: &[(usize, Vec<glidepath_features::Match>)],
        frame: &FramePoints,
        f: f64,
        w: u32,
        h: u32,
        sample: Option<&TelemetrySample>,
    ) -> Option<Detection> {
        if !self.cfg.detect.perspective {
            return None;
        }
        let min_matches = self.cfg.detect.min_matches;
        // `fit` takes the model from the config: a homography for these two
        // tries only, the configured model back after them.
        let saved = std::mem::replace(&mut self.cfg.detect.model, FitModel::Homography);
        let mut fit = None;
        for (li, matches) in scored.iter().take(2) {
            if matches.len() < min_matches {
                break;
            }
            let mut unused = None;
            let target = Target::Library(*li);
            if let Ok(d) = self.try_target(target, matches, frame, f, w, h, sample, &mut unused) {
                fit = Some(d);
                break;
            }
        }
        self.cfg.detect.model = saved;
        fit
    }

    /// Where to look closer (reference, similarity): the fit with the most
    /// inliers anywhere in the reference (its context locates it even when
    /// the runway itself shows few keypoints), then the one with the most
    /// near the runway, when that is another reference's. Each needs at least
    /// [`ZOOM_MIN_INLIERS`] of the kind it is ranked by. `factor` is the
    /// frame's downscale before SIFT.
    fn zoom_candidates(
        &self,
        scored: &[(usize, Vec<Match>)],
        frame: &FramePoints,
        factor: f64,
    ) -> Vec<(usize, M3)> {
        let params = RansacParams {
            // Pixels of the frame SIFT saw, as in `fit_polygon`.
            threshold: self.cfg.detect.ransac_threshold_px * factor,
            max_iters: self.cfg.detect.ransac_iters,
            seed: 0x7a6f_6f6d,
            ..Default::default()
        };
        // (reference, inliers, inliers near the runway, similarity)
        let mut fits: Vec<(usize, usize, usize, M3)> = Vec::new();
        for (li, matches) in scored.iter().filter(|(_, m)| m.len() >= ZOOM_MIN_INLIERS) {
            let kp = &self.lib.references[*li].features.keypoints;
            let src: Vec<[f64; 2]> = matches
                .iter()
                .map(|m| [kp[m.query].x as f64, kp[m.query].y as f64])
                .collect();
            let dst: Vec<[f64; 2]> = matches.iter().map(|m| frame.pixels[m.train]).collect();
            let Ok(fit) = find_similarity(&src, &dst, &params) else {
                continue;
            };
            if check_roll(&fit.h).is_err() {
                continue;
            }
            let corners = &self.lib.references[*li].corners;
            let near = runway_support(&src, &fit.inliers, corners, None);
            let all = fit.inliers.iter().filter(|&&b| b).count();
            fits.push((*li, all, near, fit.h));
        }
        let by = |key: fn(&(usize, usize, usize, M3)) -> usize| {
            fits.iter()
                .filter(|f| key(f) >= ZOOM_MIN_INLIERS)
                .max_by(|a, b| key(a).cmp(&key(b)).then(b.0.cmp(&a.0)))
                .map(|f| (f.0, f.3))
        };
        let mut views: Vec<(usize, M3)> = by(|f| f.1).into_iter().collect();
        if let Some(v) = by(|f| f.2) {
            if views.iter().all(|u| u.0 != v.0) {
                views.push(v);
            }
        }
        views
    }

    /// The whole image of reference `li` (the runway and the context it was
    /// cut with) mapped into the frame by `m`, grown by half its size on every
    /// side and to at least [`ZOOM_MIN_PX`] across, clipped to the frame. None
    /// when it maps off the frame or covers most of it (nothing to zoom).
    fn zoom_region(&self, li: usize, m: &M3, w: u32, h: u32) -> Option<BBox> {
        let r = &self.lib.references[li];
        let (rw, rh) = (r.width as f64, r.height as f64);
        let mut b = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for p in [[0.0, 0.0], [rw, 0.0], [rw, rh], [0.0, rh]] {
            let (q, wv) = apply_homography(m, p)?;
            if wv.is_nan() || wv <= 0.0 {
                return None;
            }
            b = [
                b[0].min(q[0]),
                b[1].min(q[1]),
                b[2].max(q[0]),
                b[3].max(q[1]),
            ];
        }
        let (cx, cy) = ((b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0);
        let half_w = ((b[2] - b[0]) * 1.0).max(ZOOM_MIN_PX / 2.0);
        let half_h = ((b[3] - b[1]) * 1.0).max(ZOOM_MIN_PX / 2.0);
        let (fw, fh) = (w as f64, h as f64);
        let region = [
            (cx - half_w).max(0.0),
            (cy - half_h).max(0.0),
            (cx + half_w).min(fw),
            (cy + half_h).min(fh),
        ];
        let big = (region[2] - region[0]) * (region[3] - region[1]) > 0.5 * fw * fh;
        let empty = region[2] - region[0] < 16.0 || region[3] - region[1] < 16.0;
        (!big && !empty && region.iter().all(|v| v.is_finite())).then_some(region)
    }

    /// This frame's ratio-test matches with the plane points of their reference
    /// keypoints, for pooling, stamped `time_s` (None without the plane model).
    fn pool_frame(
        &self,
        time_s: f64,
        scored: &[(usize, Vec<Match>)],
        frame: &FramePoints,
        sample: Option<&TelemetrySample>,
    ) -> Option<PoolFrame> {
        let geo = self.plane.as_ref()?;
        let attitude = sample.and_then(attitude);
        let matches = scored
            .iter()
            .filter_map(|(li, ms)| {
                let ground = geo.references.get(*li)?.as_deref()?;
                let pairs: Vec<_> = ms
                    .iter()
                    .filter_map(|m| {
                        let g = (*ground.get(m.query)?)?;
                        let n = (*frame.normalised.get(m.train)?)?;
                        Some((m.query, g, n))
                    })
                    .collect();
                (!pairs.is_empty()).then_some((*li, pairs))
            })
            .collect();
        Some(PoolFrame {
            time_s,
            attitude,
            matches,
        })
    }

    /// The camera pose fitted to this frame's matches pooled with those of the
    /// recent searches that found nothing (see [`PoolFrame`]), for the
    /// references in this frame's order (the most matches first, three at most).
    /// None when there is nothing to pool.
    fn detect_pooled(
        &self,
        now: &PoolFrame,
        factor: f64,
        w: u32,
        h: u32,
        sample: Option<&TelemetrySample>,
        weak: &mut Vec<Detection>,
    ) -> Option<Result<Detection, String>> {
        let geo = self.plane.as_ref()?;
        let dc = &self.cfg.detect;
        let mount = body_to_camera(&self.camera);
        let past: Vec<(&PoolFrame, nalgebra::Matrix3<f64>)> = self
            .pool
            .iter()
            .filter(|p| p.time_s < now.time_s && now.time_s - p.time_s <= dc.pool_max_age_s)
            .filter_map(|p| match (&p.attitude, &now.attitude) {
                (Some(a), Some(b)) => Some((p, ray_rotation(&mount, a, b))),
                // Without telemetry the camera is taken not to have turned.
                (None, None) => Some((p, nalgebra::Matrix3::identity())),
                // An attitude on one side only: no common frame.
                _ => None,
            })
            .collect();
        if past.is_empty() {
            return None;
        }
        let params = plane_ransac(dc, &geo.lens, factor, 0x706f_6f6c);
        let mut why: Vec<String> = Vec::new();
        for (li, current) in now.matches.iter().take(3) {
            if current.len() < dc.pool_min_current {
                continue;
            }
            let (mut keys, mut ground, mut norm) = (Vec::new(), Vec::new(), Vec::new());
            for &(k, g, n) in current {
                keys.push(k);
                ground.push(g);
                norm.push(n);
            }
            let mut frames = 1;
            for (p, r) in &past {
                let Some((_, pairs)) = p.matches.iter().find(|(i, _)| i == li) else {
                    continue;
                };
                frames += 1;
                for &(k, g, n) in pairs {
                    let v = r * nalgebra::Vector3::new(n[0], n[1], 1.0);
                    if v[2] > 0.0 && (v[0] / v[2]).is_finite() && (v[1] / v[2]).is_finite() {
                        keys.push(k);
                        ground.push(g);
                        norm.push([v[0] / v[2], v[1] / v[2]]);
                    }
                }
            }
            if ground.len() == current.len() {
                continue;
            }
            // A pose short only of the counts below, for the photometric check.
            let short = std::cell::Cell::new(None);
            let judge = |fit: PlaneFit| -> Result<Fit, String> {
                let mine = fit
                    .inliers
                    .iter()
                    .take(current.len())
                    .filter(|&&b| b)
                    .count();
                let mut distinct: Vec<usize> = keys
                    .iter()
                    .zip(&fit.inliers)
                    .filter(|(_, &b)| b)
                    .map(|(&k, _)| k)
                    .collect();
                distinct.sort_unstable();
                distinct.dedup();
                let best = short.get().map_or(0, |(_, n, _)| n);
                if dc.weak_min_inliers > 0 && distinct.len() >= dc.weak_min_inliers.max(best + 1) {
                    short.set(Some((fit.pose, distinct.len(), mine)));
                }
                if mine < dc.pool_min_current {
                    return Err(format!(
                        "{mine} of the pose's inliers from this frame (< {})",
                        dc.pool_min_current
                    ));
                }
                // No keypoint from the past that this frame lacks: not a pooled
                // detection but this frame's own pose, for a reference its
                // search did not accept (measured: with another airfield's
                // references one such pose, its 11 keypoints also matched in
                // earlier frames, started a false track).
                if distinct.len() <= mine {
                    return Err(format!(
                        "the past frames add no keypoint to this frame's {mine} inliers"
                    ));
                }
                if distinct.len() < dc.min_inliers {
                    return Err(format!(
                        "{} distinct reference keypoints over {frames} frames (< {})",
                        distinct.len(),
                        dc.min_inliers
                    ));
                }
                if (fit.count as f64) < dc.min_inlier_ratio * ground.len() as f64 {
                    return Err(format!(
                        "{} of {} pooled matches are inliers",
                        fit.count,
                        ground.len()
                    ));
                }
                let mut out = self.fit_from_pose(geo, fit.pose, distinct.len(), w, h, sample)?;
                out.strength = mine;
                Ok(out)
            };
            // The pose best explaining all the pooled matches; failing that,
            // this frame's own pose, polished on them (past frames may
            // outnumber this one and pull RANSAC onto their own outliers).
            let n_cur = current.len();
            let outcome = fit_plane_pose(&ground, &norm, &params)
                .map_err(|e| e.to_string())
                .and_then(&judge)
                .or_else(|e| {
                    fit_plane_pose(&ground[..n_cur], &norm[..n_cur], &params)
                        .and_then(|f| polish(f.pose, &ground, &norm, params.threshold))
                        .map_err(|_| e)
                        .and_then(&judge)
                });
            let detection = |fit: Fit| Detection {
                corners: fit.corners,
                bbox: fit.bbox,
                lib_index: *li,
                reference: Some(self.lib.references[*li].index),
                inliers: fit.inliers,
                strength: fit.strength,
                matches: ground.len(),
                chain: 0,
                h: fit.h,
                w_sign: fit.w_sign,
                pose: fit.pose,
                frame_features: None,
                lights: false,
                confirm_only: false,
                pooled_frames: frames,
                verified: None,
            };
            match outcome {
                Ok(fit) => return Some(Ok(detection(fit))),
                Err(e) => {
                    why.push(format!("reference {}: {e}", self.lib.references[*li].index));
                    let weak_fit = short.take().and_then(|(pose, n, mine)| {
                        let mut fit = self.fit_from_pose(geo, pose, n, w, h, sample).ok()?;
                        fit.strength = mine;
                        Some(fit)
                    });
                    weak.extend(weak_fit.map(detection));
                }
            }
        }
        (!why.is_empty()).then(|| Err(why.join(", ")))
    }

    /// The keyframe matched against a frame's features, unless its chain is at
    /// its limit or it has too few matches (None: not tried).
    fn match_keyframe(
        &mut self,
        frame: &FramePoints,
        f: f64,
        w: u32,
        h: u32,
        sample: Option<&TelemetrySample>,
    ) -> Option<Result<Detection, String>> {
        let dc = &self.cfg.detect;
        let kf = self
            .keyframe
            .as_ref()
            .filter(|kf| kf.chain < dc.keyframe_max_chain)?;
        let matches = match_grouped(
            &kf.descriptors,
            kf.groups,
            &frame.descriptors,
            frame.groups,
            dc.ratio,
            false,
        );
        if matches.len() < dc.min_matches {
            return None;
        }
        let out = self.try_target(
            Target::Keyframe(kf),
            &matches,
            frame,
            f,
            w,
            h,
            sample,
            &mut None,
        );
        if out.is_err() {
            self.stats.rejected += 1;
        }
        Some(out)
    }

    /// Fits a homography from a reference's (or keyframe's) matched points to the
    /// frame and maps the runway polygon `corners` through it, with every
    /// telemetry-free and telemetry sanity check.
    #[allow(clippy::too_many_arguments)]
    fn fit_polygon(
        &self,
        src: &[[f64; 2]],
        dst: &[[f64; 2]],
        corners: &Quad,
        has_corners: bool,
        pre: Option<(&M3, f64)>,
        factor: f64,
        w: u32,
        h: u32,
        sample: Option<&TelemetrySample>,
    ) -> Result<Fit, String> {
        let dc = &self.cfg.detect;
        let params = RansacParams {
            threshold: dc.ransac_threshold_px * factor,
            max_iters: dc.ransac_iters,
            confidence: 0.995,
            seed: 0x6c69_6465,
            ..Default::default()
        };
        // The plane model's scenarios keep the homography for what it cannot fit.
        let model = if self.plane.is_none() {
            dc.model
        } else {
            FitModel::Homography
        };
        let hm = match model {
            FitModel::Similarity => find_similarity(src, dst, &params),
            FitModel::Homography => find_homography(src, dst, &params),
        }
        .map_err(|e| e.to_string())?;
        let mut inl = hm.inliers.iter().filter(|&&b| b).count();
        let mut weak = false;
        let ratio_ok = |inl: usize| {
            if (inl as f64) < dc.min_inlier_ratio * src.len() as f64 {
                return Err(format!("{inl} of {} matches are inliers", src.len()));
            }
            Ok(())
        };
        if model == FitModel::Similarity {
            ratio_ok(inl)?;
            check_roll(&hm.h)?;
            // What places the runway is what lies near it (see `runway_support`).
            let near = runway_support(src, &hm.inliers, corners, pre.map(|p| p.0));
            // Too few to stand alone, enough for the pixels to judge.
            weak = near < dc.min_runway_inliers;
            let checkable = dc.weak_min_inliers > 0 && near >= dc.weak_min_inliers && pre.is_none();
            if weak && !checkable {
                return Err(format!(
                    "{near} inliers near the runway (< {}), {inl} in all",
                    dc.min_runway_inliers
                ));
            }
            inl = near;
        } else if inl < dc.min_inliers {
            return Err(format!("{inl} inliers (< {})", dc.min_inliers));
        } else {
            ratio_ok(inl)?;
            if self.plane.is_none() {
                let near = runway_support(src, &hm.inliers, corners, pre.map(|p| p.0));
                if near < dc.min_runway_inliers {
                    return Err(format!(
                        "{near} inliers near the runway (< {}), {inl} in all",
                        dc.min_runway_inliers
                    ));
                }
            }
        }
        // Which side of the homography's horizon the scene is on: that of the inliers.
        let Some(first) = hm.inliers.iter().position(|&b| b) else {
            return Err("no inliers".into());
        };
        let w_sign = apply_homography(&hm.h, src[first])
            .map(|(_, wv)| wv.signum())
            .ok_or_else(|| Reject::Degenerate.to_string())?;
        // Local area scale of a projective map is det(H) / w^3: compare w at the
        // (unclipped) runway corners with its median over the inliers.
        if dc.max_scale_ratio > 0.0 {
            let hh = &hm.h;
            let wf = |p: [f64; 2]| w_sign * (hh[2][0] * p[0] + hh[2][1] * p[1] + hh[2][2]);
            let mut wi: Vec<f64> = src
                .iter()
                .zip(&hm.inliers)
                .filter(|(_, &b)| b)
                .map(|(&p, _)| wf(p))
                .collect();
            wi.sort_by(f64::total_cmp);
            let wm = wi.get(wi.len() / 2).copied().unwrap_or(0.0);
            if wm <= 0.0 {
                return Err(Reject::Degenerate.to_string());
            }
            for &c in corners.iter() {
                // With a keyframe, the corner in the keyframe (skipped when it is
                // behind the keyframe's camera).
                let c = match pre {
                    None => c,
                    Some((p, sign)) => match apply_homography(p, c) {
                        Some((q, wp)) if wp * sign > 0.0 => q,
                        _ => continue,
                    },
                };
                let wc = wf(c);
                if wc <= 0.0 {
                    // Behind the camera: clipped below, judged by the polygon checks.
                    continue;
                }
                let ratio = (wm / wc).powi(3);
                if ratio > dc.max_scale_ratio || ratio < 1.0 / dc.max_scale_ratio {
                    return Err(format!(
                        "homography scale at a runway corner is {ratio:.1}x that at the inliers"
                    ));
                }
            }
        }
        // The whole map from the polygon's space to the frame, and which sign of its
        // w is in front of the camera.
        let (total, total_sign) = match pre {
            None => (hm.h, w_sign),
            Some((p, sign)) => (compose(&hm.h, p), w_sign * sign),
        };
        if has_corners && near_below_far(&total, corners, total_sign) == Some(false) {
            return Err(Reject::NearAboveFar.to_string());
        }
        let (poly_ref, mapped, all_in_front) = map_polygon(&total, corners, total_sign)
            .ok_or_else(|| Reject::Degenerate.to_string())?;
        let bbox = check_polygon_general(
            &poly_ref,
            &mapped,
            has_corners && all_in_front,
            w as f64,
            h as f64,
            dc.min_area_px,
        )
        .map_err(|e| e.to_string())?;
        let quad: Option<Quad> = if all_in_front {
            Some([mapped[0], mapped[1], mapped[2], mapped[3]])
        } else {
            None
        };
        if let (Some(c), true) = (quad, has_corners) {
            self.check_size(&c, sample).map_err(|e| e.to_string())?;
            self.check_position(&c, sample).map_err(|e| e.to_string())?;
        }
        if has_corners && !all_in_front {
            self.check_clipped(sample).map_err(|e| e.to_string())?;
        }
        Ok(Fit {
            corners: quad,
            bbox,
            inliers: inl,
            strength: inl,
            guided_matches: None,
            h: total,
            w_sign: total_sign,
            pose: None,
            weak,
        })
    }

    /// One candidate (a library reference or the keyframe) against the frame's
    /// matched features: the plane model when the candidate's keypoints are on
    /// the runway plane, else a free homography; then every sanity check.
    #[allow(clippy::too_many_arguments)]
    fn try_target(
        &self,
        target: Target<'_>,
        matches: &[Match],
        frame: &FramePoints,
        factor: f64,
        w: u32,
        h: u32,
        sample: Option<&TelemetrySample>,
        weak: &mut Option<Detection>,
    ) -> Result<Detection, String> {
        let (lib_index, reference, chain) = match target {
            Target::Library(li) => (li, Some(self.lib.references[li].index), 0),
            Target::Keyframe(kf) => (kf.lib_index, None, kf.chain + 1),
        };
        let confirm_only = matches!(target, Target::Keyframe(kf) if kf.from_lights);
        let detection = |fit: Fit, n_matches: usize| Detection {
            corners: fit.corners,
            bbox: fit.bbox,
            lib_index,
            reference,
            inliers: fit.inliers,
            strength: fit.strength,
            matches: fit.guided_matches.unwrap_or(0).max(n_matches),
            chain,
            h: fit.h,
            w_sign: fit.w_sign,
            pose: fit.pose,
            frame_features: None,
            lights: false,
            confirm_only,
            pooled_frames: 1,
            verified: None,
        };
        let ground = match target {
            Target::Library(li) => self
                .plane
                .as_ref()
                .and_then(|g| g.references.get(li))
                .and_then(|g| g.as_deref()),
            Target::Keyframe(kf) => kf.ground.as_deref(),
        };
        let fit = match (&self.plane, ground) {
            (Some(geo), Some(ground)) => {
                let (mut g, mut n, mut dist) = (Vec::new(), Vec::new(), Vec::new());
                for m in matches {
                    if let (Some(Some(a)), Some(Some(b))) =
                        (ground.get(m.query), frame.normalised.get(m.train))
                    {
                        g.push(*a);
                        n.push(*b);
                        dist.push(m.distance);
                    }
                }
                let (descriptors, groups) = match target {
                    Target::Library(li) => {
                        let r = &self.lib.references[li];
                        (&r.features.descriptors, r.groups)
                    }
                    Target::Keyframe(kf) => (&kf.descriptors, kf.groups),
                };
                let guide = frame.grid.as_ref().map(|grid| {
                    (
                        GuideSource {
                            ground,
                            descriptors,
                            groups,
                        },
                        GuideFrame {
                            pixels: &frame.pixels,
                            normalised: &frame.normalised,
                            descriptors: &frame.descriptors,
                            groups: frame.groups,
                            grid,
                        },
                    )
                });
                let seed = Seed {
                    ground: &g,
                    norm: &n,
                    distance: &dist,
                    total: matches.len(),
                };
                let mut weak_fit = None;
                let fit = self.fit_pose(geo, seed, guide, factor, w, h, sample, &mut weak_fit);
                // Only a library reference's weak pose is worth a look: a
                // keyframe's carries the keyframe's own error.
                if matches!(target, Target::Library(_)) {
                    *weak = weak_fit.map(|f| detection(f, matches.len()));
                }
                fit?
            }
            _ => {
                let src: Vec<[f64; 2]> = match target {
                    Target::Library(li) => {
                        let kp = &self.lib.references[li].features.keypoints;
                        matches
                            .iter()
                            .map(|m| [kp[m.query].x as f64, kp[m.query].y as f64])
                            .collect()
                    }
                    Target::Keyframe(kf) => matches.iter().map(|m| kf.points[m.query]).collect(),
                };
                let dst: Vec<[f64; 2]> = matches.iter().map(|m| frame.pixels[m.train]).collect();
                let (corners, has_corners, pre) = match target {
                    Target::Library(li) => {
                        let r = &self.lib.references[li];
                        (r.corners, r.has_corners, None)
                    }
                    Target::Keyframe(kf) => (kf.corners, kf.has_corners, Some((&kf.h, kf.w_sign))),
                };
                self.fit_polygon(&src, &dst, &corners, has_corners, pre, factor, w, h, sample)?
            }
        };
        if fit.weak {
            let why = format!(
                "{} inliers near the runway (< {}): left to the pixels",
                fit.inliers, self.cfg.detect.min_runway_inliers
            );
            *weak = Some(detection(fit, matches.len()));
            return Err(why);
        }
        Ok(detection(fit, matches.len()))
    }

    /// The plane model: the camera pose fitted to ground-point ↔ image-point
    /// matches (see [`crate::plane`]), grown by guided matching (see
    /// [`crate::guided`]) when `guide` is given, and the runway rectangle of
    /// runway.json projected through it.
    #[allow(clippy::too_many_arguments)]
    fn fit_pose(
        &self,
        geo: &PlaneGeometry,
        seed: Seed<'_>,
        guide: Option<(GuideSource<'_>, GuideFrame<'_>)>,
        factor: f64,
        w: u32,
        h: u32,
        sample: Option<&TelemetrySample>,
        weak: &mut Option<Fit>,
    ) -> Result<Fit, String> {
        let dc = &self.cfg.detect;
        let lens = &geo.lens;
        let params = plane_ransac(dc, lens, factor, 0x6c69_6465);
        let total = seed.total;
        let mut fit = fit_plane_pose(seed.ground, seed.norm, &params).map_err(|e| e.to_string())?;
        let strength = fit.count;
        let mut guided_total = None;
        if let Some((src, frame)) = guide.filter(|_| fit.count >= GUIDED_MIN_SEED) {
            // The seed's inliers say how far apart correct descriptors are in
            // this frame's light and weather.
            let max_d = fit
                .inliers
                .iter()
                .zip(seed.distance)
                .filter(|(&b, _)| b)
                .map(|(_, &d)| d)
                .fold(0.0f32, f32::max)
                * GUIDED_DISTANCE_SLACK;
            // A wide pass about the seed's pose, then a narrow one about the
            // refitted pose, whose rivals are still those of the wide radius.
            let wide = dc.guided_radius_px * factor;
            let passes = [
                Radii {
                    accept_px: wide,
                    compete_px: wide,
                },
                Radii {
                    accept_px: 2.0 * dc.ransac_threshold_px * factor,
                    compete_px: wide,
                },
            ];
            for radii in passes {
                let (g, n) =
                    guided_matches(&fit.pose, lens, &src, &frame, radii, dc.guided_ratio, max_d);
                match polish(fit.pose, &g, &n, params.threshold) {
                    Ok(f) if f.count > fit.count => {
                        fit = f;
                        guided_total = Some(g.len());
                    }
                    _ => break,
                }
            }
        }
        let inl = fit.count;
        if inl < dc.min_inliers {
            // Kept for the photometric check (see [`crate::verify`]) if it
            // passes every other check; guided matching has had its chance.
            if dc.weak_min_inliers > 0 && inl >= dc.weak_min_inliers && guided_total.is_none() {
                *weak = self.fit_from_pose(geo, fit.pose, inl, w, h, sample).ok();
            }
            return Err(format!("{inl} inliers (< {})", dc.min_inliers));
        }
        // A seed too weak on its own is rescued only if guided matching adds
        // `GUIDED_MIN_GAIN` inliers: a wrong pose gains a few by chance
        // (measured: a 7-inlier pose from another airfield's references grew
        // to 9 and was accepted without this rule).
        if strength < dc.min_inliers && inl < strength + GUIDED_MIN_GAIN {
            return Err(format!(
                "{strength} inliers (< {}); guided matching found only {inl}",
                dc.min_inliers
            ));
        }
        if (inl as f64) < dc.min_inlier_ratio * total as f64 {
            return Err(format!("{inl} of {total} matches are inliers"));
        }
        let mut out = self.fit_from_pose(geo, fit.pose, inl, w, h, sample)?;
        out.strength = strength;
        out.guided_matches = guided_total;
        Ok(out)
    }

    /// The runway rectangle of runway.json projected through a camera pose over
    /// the plane, clipped where the frame cannot see, with every sanity check.
    fn fit_from_pose(
        &self,
        geo: &PlaneGeometry,
        pose: PlanePose,
        inl: usize,
        w: u32,
        h: u32,
        sample: Option<&TelemetrySample>,
    ) -> Result<Fit, String> {
        let dc = &self.cfg.detect;
        let lens = &geo.lens;
        let corners = geo.model.corners;
        let depth = |g: Ground| pose.camera_point(g)[2];
        if !(depth(corners[1]) > 0.0 && depth(corners[2]) > 0.0) {
            return Err("the runway's far end is behind the camera".into());
        }
        let hn = pose.homography();
        if near_below_far(&hn, &corners, 1.0) == Some(false) {
            return Err(Reject::NearAboveFar.to_string());
        }
        // Ground nearer than any the frame can see is outside the frame: clip the
        // runway there (with a factor 2 of margin) rather than at the camera, so
        // that the outline of a runway passing under the aircraft stays finite.
        let tl = geo.normalised([0.0, 0.0]);
        let br = geo.normalised([w as f64, h as f64]);
        let far_depth = depth(corners[1]).max(depth(corners[2]));
        let visible = match (tl, br) {
            (Some(a), Some(b)) => pose.min_visible_depth(a[0], b[0], a[1], b[1]),
            _ => None,
        };
        let clip = visible.map_or(0.0, |d| 0.5 * d).max(1e-3 * far_depth);
        let ground_poly = clip_polygon(&corners, |g| depth(g) - clip);
        if ground_poly.len() < 3 {
            return Err(Reject::Degenerate.to_string());
        }
        let all_in_front = ground_poly.len() == 4 && corners.iter().all(|&c| depth(c) > clip);
        let mut mapped = Vec::with_capacity(ground_poly.len());
        for &g in &ground_poly {
            let n = pose
                .project(g)
                .ok_or_else(|| Reject::Degenerate.to_string())?;
            mapped.push(lens.normalised_to_pixel(n[0], n[1]));
        }
        // The rectangle seen from above with y to the right, as in an image.
        let seen: Vec<[f64; 2]> = ground_poly.iter().map(|g| [g[0], -g[1]]).collect();
        let bbox = check_polygon_general(
            &seen,
            &mapped,
            all_in_front,
            w as f64,
            h as f64,
            dc.min_area_px,
        )
        .map_err(|e| e.to_string())?;
        let quad: Option<Quad> = all_in_front.then(|| [mapped[0], mapped[1], mapped[2], mapped[3]]);
        if let Some(c) = quad {
            self.check_size(&c, sample).map_err(|e| e.to_string())?;
            self.check_position(&c, sample).map_err(|e| e.to_string())?;
        } else {
            self.check_clipped(sample).map_err(|e| e.to_string())?;
        }
        // The map ground → pixels (exact without lens distortion), for the record.
        let k = [
            [lens.fx, 0.0, lens.cx],
            [0.0, lens.fy, lens.cy],
            [0.0, 0.0, 1.0],
        ];
        Ok(Fit {
            corners: quad,
            bbox,
            inliers: inl,
            strength: inl,
            guided_matches: None,
            h: compose(&k, &hn),
            w_sign: 1.0,
            pose: Some(pose),
            weak: false,
        })
    }

    /// With telemetry and runway.json: an outline clipped at the homography's
    /// horizon says part of the runway is behind the camera. That is only possible
    /// close to (or past) the threshold, or when the aircraft points well away from
    /// the runway; if every runway corner lies more than
    /// [`CLIPPED_MIN_AHEAD_M`] ahead of the aircraft along its heading, the clipped
    /// outline is absurd. The margin absorbs GNSS error and attitude; it never
    /// rejects anything without telemetry.
    fn check_clipped(&self, sample: Option<&TelemetrySample>) -> Result<(), Reject> {
        let (Some(s), Some(r), Some(lf)) = (sample, &self.runway, &self.threshold_frame) else {
            return Ok(());
        };
        let a = lf.to_enu(s.lat_deg, s.lon_deg, s.alt_m);
        let e = lf.to_enu(r.end.lat, r.end.lon, r.end.alt_m);
        let Some(min_ahead) =
            min_corner_ahead_m([a[0], a[1]], [e[0], e[1]], r.width_m, s.heading_deg)
        else {
            return Ok(());
        };
        if min_ahead > CLIPPED_MIN_AHEAD_M {
            return Err(Reject::ClippedFar { ahead_m: min_ahead });
        }
        Ok(())
    }

    /// With telemetry and runway.json: the threshold's centre (the near
    /// corners' midpoint) must be within `position_tolerance` of the image width
    /// of where the bearing to it (GNSS position against runway.json) and the
    /// attitude (heading, pitch and roll) put it across the image. Only the
    /// horizontal position is checked: the vertical one would need the camera's
    /// mount pitch to better than the angle of attack, which the static point
    /// (the mount [`body_to_camera`] takes) leaves out. GNSS and heading are not
    /// trusted, so the default (0.25 of the width, about ±14° at a 56° field of
    /// view) is generous; it catches a detection on the wrong side of the
    /// frame, such as a second runway or a road. Skipped within 200 m of the
    /// threshold, where the bearing turns fast.
    fn check_position(&self, c: &Quad, sample: Option<&TelemetrySample>) -> Result<(), Reject> {
        let tol = self.cfg.detect.position_tolerance;
        let (Some(s), Some(lf), true) = (sample, &self.threshold_frame, tol > 0.0) else {
            return Ok(());
        };
        let a = lf.to_enu(s.lat_deg, s.lon_deg, s.alt_m);
        // From the aircraft to the threshold: north, east, down.
        let (n, e, d) = (-a[1], -a[0], a[2]);
        if n.hypot(e) <= 200.0 || n.hypot(e).is_nan() {
            return Ok(());
        }
        let Some(expected) = threshold_u(&self.camera, [n, e, d], s) else {
            return Ok(());
        };
        let measured = 0.5 * (c[0][0] + c[3][0]);
        let offset = (measured - expected).abs();
        if offset > tol * self.camera.width as f64 || offset.is_nan() {
            return Err(Reject::Position { offset_px: offset });
        }
        Ok(())
    }

    /// With telemetry and runway.json: the near edge must be within a generous
    /// factor of what the slant distance to the threshold predicts.
    fn check_size(&self, c: &Quad, sample: Option<&TelemetrySample>) -> Result<(), Reject> {
        let (Some(s), Some(r), Some(lf)) = (sample, &self.runway, &self.threshold_frame) else {
            return Ok(());
        };
        let enu = lf.to_enu(s.lat_deg, s.lon_deg, s.alt_m);
        let d = (enu[0] * enu[0] + enu[1] * enu[1] + enu[2] * enu[2]).sqrt();
        if !(d.is_finite() && d > 1.0) {
            return Ok(());
        }
        let expected = self.camera.fx * r.width_m / d;
        let measured = near_edge_px(c);
        let tol = self.cfg.detect.size_tolerance;
        if measured > expected * tol || measured < expected / tol {
            return Err(Reject::Size {
                measured_px: measured,
                expected_px: expected,
            });
        }
        Ok(())
    }
}

/// A clipped reference polygon, its image, and whether nothing was clipped.
type MappedPolygon = (Vec<[f64; 2]>, Vec<[f64; 2]>, bool);

/// Maps the reference polygon through `h`, clipping it first to the part in front
/// of the camera (the side of the homography's horizon where `w` has `w_sign`).
/// Returns the (clipped) reference polygon, its image, and whether nothing was clipped.
/// The inliers of a fit whose reference point lies near the runway: within
/// the runway's box in the reference grown by [`RUNWAY_NEIGHBOURHOOD`] of its
/// size on every side (`pre` maps the runway's corners into the space of `src`
/// when that is a keyframe's). A reference is cut with context around the
/// runway, and the cockpit's frame, the glare shield or the horizon can fill
/// that context: a fit to them matches the frame's own cockpit or skyline and
/// says nothing of where the runway is. Matches on and beside the runway do.
fn runway_support(src: &[[f64; 2]], inliers: &[bool], corners: &Quad, pre: Option<&M3>) -> usize {
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for &c in corners {
        let c = match pre {
            None => c,
            Some(m) => match apply_homography(m, c) {
                Some((q, _)) => q,
                None => return 0,
            },
        };
        b = [
            b[0].min(c[0]),
            b[1].min(c[1]),
            b[2].max(c[0]),
            b[3].max(c[1]),
        ];
    }
    let gx = (b[2] - b[0]) * RUNWAY_NEIGHBOURHOOD;
    let gy = (b[3] - b[1]) * RUNWAY_NEIGHBOURHOOD;
    let near = |p: &[f64; 2]| {
        p[0] >= b[0] - gx && p[0] <= b[2] + gx && p[1] >= b[1] - gy && p[1] <= b[3] + gy
    };
    src.iter()
        .zip(inliers)
        .filter(|(p, &inlier)| inlier && near(p))
        .count()
}

/// Refuses a similarity that turns the reference by more than [`MAX_ROLL_CHANGE_DEG`].
fn check_roll(m: &M3) -> Result<(), String> {
    let roll = m[1][0].atan2(m[0][0]).to_degrees();
    if roll.abs() > MAX_ROLL_CHANGE_DEG {
        return Err(format!(
            "the fit turns the reference by {roll:.0} deg (more than {MAX_ROLL_CHANGE_DEG})"
        ));
    }
    Ok(())
}

fn map_polygon(h: &[[f64; 3]; 3], quad: &Quad, w_sign: f64) -> Option<MappedPolygon> {
    let wf = |p: [f64; 2]| w_sign * (h[2][0] * p[0] + h[2][1] * p[1] + h[2][2]);
    let ws: Vec<f64> = quad.iter().map(|&p| wf(p)).collect();
    let scale = ws.iter().fold(0.0f64, |a, b| a.max(b.abs())).max(1e-12);
    let eps = 1e-3 * scale;
    let all_in_front = ws.iter().all(|&v| v > eps);
    let mut clipped = Vec::with_capacity(6);
    for i in 0..4 {
        let (a, b) = (quad[i], quad[(i + 1) % 4]);
        let (wa, wb) = (ws[i], ws[(i + 1) % 4]);
        if wa > eps {
            clipped.push(a);
        }
        if (wa > eps) != (wb > eps) {
            let t = (eps - wa) / (wb - wa);
            clipped.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
    }
    if clipped.len() < 3 {
        return None;
    }
    let mut mapped = Vec::with_capacity(clipped.len());
    for &p in &clipped {
        mapped.push(apply_homography(h, p)?.0);
    }
    Some((clipped, mapped, all_in_front))
}

/// The part of polygon `poly` where the affine function `f` is positive
/// (Sutherland–Hodgman against one line).
fn clip_polygon(poly: &[[f64; 2]], f: impl Fn([f64; 2]) -> f64) -> Vec<[f64; 2]> {
    let n = poly.len();
    let mut out = Vec::with_capacity(n + 2);
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let (fa, fb) = (f(a), f(b));
        if fa > 0.0 {
            out.push(a);
        }
        if (fa > 0.0) != (fb > 0.0) {
            let t = fa / (fa - fb);
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
    }
    out
}

/// Whether a detection refused for disagreeing with the track (`now`: its box
/// and the track's box) confirms the one refused on the attempt before
/// (`before`): the earlier box, moved along with the track since, overlaps the
/// new one by at least `min_iou`.
fn corroborates(before: (BBox, BBox), now: (BBox, BBox), min_iou: f64) -> bool {
    let ((b0, t0), (b1, t1)) = (before, now);
    let shift = [
        (t1[0] + t1[2] - t0[0] - t0[2]) / 2.0,
        (t1[1] + t1[3] - t0[1] - t0[3]) / 2.0,
    ];
    let moved = [
        b0[0] + shift[0],
        b0[1] + shift[1],
        b0[2] + shift[0],
        b0[3] + shift[1],
    ];
    iou(&moved, &b1) >= min_iou
}

/// Whether box `b`'s size (the square root of its area) differs from `a`'s by
/// more than the factor `limit` either way (`limit` ≤ 1 disables the test). A
/// tracker's template is the runway as it looked at the last detection; once
/// the runway has grown (or shrunk) by this much the template is stale and
/// detection should run before the scheduled refinement.
fn scale_changed(a: &BBox, b: &BBox, limit: f64) -> bool {
    if limit <= 1.0 {
        return false;
    }
    let (sa, sb) = (bbox_area(a).sqrt(), bbox_area(b).sqrt());
    if !(sa > 0.0 && sb > 0.0) {
        return false;
    }
    let r = sb / sa;
    r > limit || r < 1.0 / limit
}

/// The static point moved across the image by the crab angle (track against
/// heading): where the aircraft moves, so also the point the ground ahead grows
/// from. `None` without telemetry or its track, below 3 m/s ground speed, or
/// with a crab beyond `max_crab_deg`.
fn flight_path_point(
    camera: &Camera,
    max_crab_deg: f64,
    sample: Option<&TelemetrySample>,
) -> Option<[f64; 2]> {
    let sp = camera.static_point;
    let s = sample?;
    let track = s.track_deg?;
    // Below a few m/s the track over ground is noise.
    if s.ground_speed_mps.is_some_and(|v| v < 3.0) {
        return None;
    }
    let crab = wrap_deg(track - s.heading_deg);
    if crab.abs() > max_crab_deg {
        return None;
    }
    // The aircraft moves along its track; the camera looks along its heading.
    // A track right of the heading puts the velocity vector right of the static point.
    Some([sp[0] + camera.fx * crab.to_radians().tan(), sp[1]])
}

/// Runway box `b` grown by `k` about the point `focus`. Approaching a runway,
/// the image expands about the focus of expansion, the point the aircraft flies
/// towards (the flight-path point, see [`flight_path_point`]), by an amount
/// proportional to inverse depth: the near end and the sides (the runway's
/// nearer parts) move out, while the top edge is the far end, a runway length
/// or more away, and hardly moves; it is kept.
fn expand_about(b: &BBox, focus: [f64; 2], k: f64) -> BBox {
    if !(k.is_finite() && k > 0.0) {
        return *b;
    }
    [
        focus[0] + (b[0] - focus[0]) * k,
        b[1],
        focus[0] + (b[2] - focus[0]) * k,
        focus[1] + (b[3] - focus[1]) * k,
    ]
}

/// The camera pose over the runway plane that the telemetry gives: the GNSS
/// position in the runway frame (origin at the landing point, x along the
/// runway, y to the left, z up), and the attitude with the camera mounted as
/// [`body_to_camera`] says.
fn telemetry_pose(camera: &Camera, runway: &Runway, s: &TelemetrySample) -> Option<PlanePose> {
    let lp = &runway.landing_point;
    let frame = glidepath_geo::RunwayFrame::new(lp.lat, lp.lon, lp.alt_m, runway.heading_deg);
    let c = frame.to_runway(s.lat_deg, s.lon_deg, s.alt_m);
    // Runway axes (along, left, up) to north, east, down.
    let (sh, ch) = runway.heading_deg.to_radians().sin_cos();
    let to_ned = nalgebra::Matrix3::new(ch, sh, 0.0, sh, -ch, 0.0, 0.0, 0.0, -1.0);
    let rot = body_to_camera(camera) * attitude(s)?.transpose() * to_ned;
    let t = -(rot * nalgebra::Vector3::new(c[0], c[1], c[2]));
    (rot.iter().chain(t.iter()).all(|v| v.is_finite())).then_some(PlanePose { rot, t })
}

/// The log's note for a detection the pixels confirmed.
fn confirmed_note(how: Confirmed, d: &Detection, s: &Support) -> String {
    match how {
        Confirmed::WeakFit => format!(
            "runway found by a weak {} the pixels confirm ({} inliers, correlation {:.2} against {:.2} elsewhere)",
            if d.pose.is_some() { "pose" } else { "fit" },
            d.inliers,
            s.at_pose,
            s.elsewhere
        ),
        Confirmed::PredictedView => format!(
            "runway found where the view the telemetry predicts correlates (moved {}, {} px; correlation {:.2} against {:.2} elsewhere)",
            s.offset.0, s.offset.1, s.at_pose, s.elsewhere
        ),
        Confirmed::PictureSearch => format!(
            "runway found by the picture search (reference {}, correlation {:.2} against {:.2} elsewhere)",
            d.reference.map_or(-1, |r| r as i64),
            s.at_pose,
            s.elsewhere
        ),
    }
}

/// The frame's grey image band-passed for the photometric checks.
fn band_passed(img: &RgbImage) -> BandPassed {
    let (w, h) = img.dimensions();
    BandPassed::new(&gray_crop(img, 0, 0, w, h, 1))
}

/// The body-to-NED rotation of a telemetry sample (heading, pitch, roll), if finite.
fn attitude(s: &TelemetrySample) -> Option<Att> {
    let (psi, th, ph) = (
        s.heading_deg.to_radians(),
        s.pitch_deg.to_radians(),
        s.roll_deg.to_radians(),
    );
    let r = nalgebra::Rotation3::from_euler_angles(ph, th, psi).into_inner();
    r.iter().all(|v| v.is_finite()).then_some(r)
}

/// The image motion a rotation of the camera from attitude `a` to `b` causes
/// (pixels to pixels; the lens distortion neglected): K B Rb^T Ra B^T K^-1,
/// B taking body to camera axes ([`body_to_camera`]).
fn camera_rotation(camera: &Camera, a: &Att, b: &Att) -> M3 {
    let k = nalgebra::Matrix3::new(
        camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0,
    );
    let k_inv = k.try_inverse().unwrap_or_else(nalgebra::Matrix3::identity);
    to_m3(&(k * ray_rotation(&body_to_camera(camera), a, b) * k_inv))
}

/// The same rotation acting on the camera's rays (normalised image points,
/// homogeneous): B Rb^T Ra B^T, with `mount` = B from [`body_to_camera`].
fn ray_rotation(mount: &nalgebra::Matrix3<f64>, a: &Att, b: &Att) -> nalgebra::Matrix3<f64> {
    mount * b.transpose() * a * mount.transpose()
}

/// Body axes (forward, right, down) to camera axes (right, down, forward).
/// The camera is fixed to the airframe, and the body's forward axis is taken
/// to point at `static_point`, where the aircraft heads (angle of attack and
/// sideslip neglected): a static point above the image centre means the
/// camera is pitched down by that angle, one beside it that it is turned.
fn body_to_camera(camera: &Camera) -> nalgebra::Matrix3<f64> {
    let axes = nalgebra::Matrix3::new(0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0);
    let [u, v] = camera.static_point;
    let ahead = nalgebra::Vector3::new(
        (u - camera.cx) / camera.fx,
        (v - camera.cy) / camera.fy,
        1.0,
    );
    if !ahead.iter().all(|x| x.is_finite()) {
        return axes;
    }
    match nalgebra::Rotation3::rotation_between(&nalgebra::Vector3::z(), &ahead) {
        Some(r) => r.into_inner() * axes,
        None => axes,
    }
}

/// Where across the image (pixel column) a point lies whose direction from the
/// aircraft is `ned` (north, east, down, metres), given the attitude of `s`,
/// for the camera mounted as [`body_to_camera`] says; `None` behind the camera.
fn threshold_u(camera: &Camera, ned: [f64; 3], s: &TelemetrySample) -> Option<f64> {
    // Into the body frame (x forward, y right, z down), then the camera's.
    let b = attitude(s)?.transpose() * nalgebra::Vector3::from(ned);
    let c = body_to_camera(camera) * b;
    let u = camera.cx + camera.fx * c[0] / c[2];
    (c[2] > 0.0 && u.is_finite()).then_some(u)
}

/// The plane pose's RANSAC options for a frame SIFT saw downscaled by
/// `factor`: `detect.ransac_threshold_px` in normalised image units.
fn plane_ransac(dc: &DetectConfig, lens: &Lens, factor: f64, seed: u64) -> PlaneRansac {
    PlaneRansac {
        threshold: dc.ransac_threshold_px * factor / lens.fx.max(lens.fy),
        max_iters: dc.ransac_iters,
        confidence: 0.995,
        seed,
    }
}

/// The inverse of a 3×3 matrix, if it is invertible.
fn inverse(m: &M3) -> Option<M3> {
    let n = nalgebra::Matrix3::from_fn(|i, j| m[i][j]).try_inverse()?;
    let out = to_m3(&n);
    out.iter().flatten().all(|v| v.is_finite()).then_some(out)
}

/// A nalgebra 3×3 matrix as a row-major array.
fn to_m3(m: &nalgebra::Matrix3<f64>) -> M3 {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

/// `a · b`, scaled to unit Frobenius norm (a positive factor, so the sign of w is kept).
pub(crate) fn compose(a: &M3, b: &M3) -> M3 {
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    let n = m.iter().flatten().map(|v| v * v).sum::<f64>().sqrt();
    if n > 0.0 && n.is_finite() {
        for v in m.iter_mut().flatten() {
            *v /= n;
        }
    }
    m
}

fn grow(b: BBox, margin: f64, w: f64, h: f64) -> BBox {
    let (bw, bh) = (b[2] - b[0], b[3] - b[1]);
    // At least 96 px of context around small boxes, so SIFT has scale space to work in.
    let mx = (bw * margin).max(48.0);
    let my = (bh * margin).max(48.0);
    [
        (b[0] - mx).max(0.0),
        (b[1] - my).max(0.0),
        (b[2] + mx).min(w),
        (b[3] + my).min(h),
    ]
}

/// The PSR at which a tracked frame's confidence reads 0.5: the tracker's own
/// threshold for a confident peak.
const PSR_HALF_CONFIDENCE: f64 = 5.0;

/// Maps the tracker's peak-to-sidelobe ratio (unbounded, larger is better) to
/// the record's 0..1 confidence: `psr / (psr + 5)`, so 5 → 0.5, 20 → 0.8.
/// A non-finite or negative PSR gives 0.
fn track_confidence(psr: f32) -> f64 {
    let p = psr as f64;
    if p.is_finite() && p > 0.0 {
        p / (p + PSR_HALF_CONFIDENCE)
    } else {
        0.0
    }
}

fn wrap_deg(a: f64) -> f64 {
    let mut x = a % 360.0;
    if x > 180.0 {
        x -= 360.0;
    } else if x < -180.0 {
        x += 360.0;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use glidepath_io::GeoPoint;

    #[test]
    fn tracked_confidence_is_monotone_in_psr_and_bounded() {
        assert_eq!(track_confidence(f32::NAN), 0.0);
        assert_eq!(track_confidence(-3.0), 0.0);
        assert!((track_confidence(5.0) - 0.5).abs() < 1e-12);
        let mut last = 0.0;
        for psr in [0.5f32, 2.0, 5.0, 10.0, 40.0, 1e6] {
            let c = track_confidence(psr);
            assert!(c > last && c < 1.0, "{psr} -> {c}");
            last = c;
        }
    }

    /// A 640×360 pinhole camera, 600 px focal length.
    fn test_camera() -> Camera {
        Camera {
            width: 640,
            height: 360,
            fx: 600.0,
            fy: 600.0,
            cx: 320.0,
            cy: 180.0,
            static_point: [320.0, 160.0],
            distortion: None,
        }
    }

    /// A telemetry sample at the origin with this attitude, degrees.
    fn sample_at(heading_deg: f64, pitch_deg: f64, roll_deg: f64) -> TelemetrySample {
        TelemetrySample {
            time_s: 0.0,
            lat_deg: 0.0,
            lon_deg: 0.0,
            alt_m: 0.0,
            roll_deg,
            pitch_deg,
            heading_deg,
            ground_speed_mps: None,
            track_deg: None,
            landing_active: true,
        }
    }

    #[test]
    fn the_threshold_lies_across_the_image_where_bearing_and_attitude_put_it() {
        // A camera looking along the body's forward axis.
        let cam = Camera {
            static_point: [320.0, 180.0],
            ..test_camera()
        };
        let att = |heading_deg: f64, roll_deg: f64| sample_at(heading_deg, 0.0, roll_deg);
        // 1000 m due north, 50 m below.
        let ned = [1000.0, 0.0, 50.0];
        let u = |h: f64, r: f64| threshold_u(&cam, ned, &att(h, r)).unwrap();
        assert!((u(0.0, 0.0) - 320.0).abs() < 1e-9);
        // Heading 10° right of it: the threshold appears 10° left.
        let left = 320.0 - 600.0 * 10f64.to_radians().tan();
        assert!((u(10.0, 0.0) - left).abs() < 1e-6);
        // Rolled right, a point below the nose moves right in the image.
        assert!(u(0.0, 20.0) > 320.0 + 5.0);
        assert!(u(0.0, -20.0) < 320.0 - 5.0);
        // Behind the aircraft: nothing.
        assert!(threshold_u(&cam, ned, &att(180.0, 0.0)).is_none());
    }

    #[test]
    fn the_camera_s_rotation_moves_the_image_as_the_attitude_says() {
        // A camera looking along the body's forward axis.
        let cam = Camera {
            static_point: [320.0, 180.0],
            ..test_camera()
        };
        let att = |heading_deg: f64, pitch_deg: f64, roll_deg: f64| {
            attitude(&sample_at(heading_deg, pitch_deg, roll_deg)).unwrap()
        };
        let at = |m: &M3, p: [f64; 2]| apply_homography(m, p).unwrap().0;
        let close = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]) < 1e-6;
        let t2 = 600.0 * 2f64.to_radians().tan();
        let level = att(40.0, 0.0, 0.0);
        // Turning 2° right: what was ahead is now 2° left.
        let m = camera_rotation(&cam, &level, &att(42.0, 0.0, 0.0));
        assert!(close(at(&m, [320.0, 180.0]), [320.0 - t2, 180.0]));
        // Nose up 2°: the scene moves down.
        let m = camera_rotation(&cam, &level, &att(40.0, 2.0, 0.0));
        assert!(close(at(&m, [320.0, 180.0]), [320.0, 180.0 + t2]));
        // Rolling right turns the scene about the image centre, anticlockwise
        // on the screen: a point right of the centre moves up.
        let m = camera_rotation(&cam, &level, &att(40.0, 0.0, 5.0));
        let p = at(&m, [420.0, 180.0]);
        assert!(p[1] < 180.0 - 5.0 && (p[0] - 420.0).abs() < 2.0, "{p:?}");
        assert!(close(at(&m, [320.0, 180.0]), [320.0, 180.0]));
        // No rotation: no motion.
        let m = camera_rotation(&cam, &level, &level);
        assert!(close(at(&m, [100.0, 50.0]), [100.0, 50.0]));
    }

    #[test]
    fn the_static_point_says_how_the_camera_is_mounted() {
        // The static point 20 px above the centre: the body's forward axis is
        // there, and the optical axis is pitched down by atan(20 / 600).
        let b = body_to_camera(&test_camera());
        let ahead = b * nalgebra::Vector3::x();
        assert!((ahead[0] / ahead[2]).abs() < 1e-12);
        assert!((ahead[1] / ahead[2] + 20.0 / 600.0).abs() < 1e-12);
        let axis = b.transpose() * nalgebra::Vector3::z();
        assert!(
            (axis[2] - (20f64 / 600.0).atan().sin()).abs() < 1e-12,
            "{axis}"
        );
        assert!(axis[1].abs() < 1e-12 && axis[0] > 0.99);
        // A pitched camera sees a body yaw move the static point sideways.
        let att = |heading_deg: f64| attitude(&sample_at(heading_deg, 0.0, 0.0)).unwrap();
        let m = camera_rotation(&test_camera(), &att(40.0), &att(42.0));
        let (p, _) = apply_homography(&m, [320.0, 160.0]).unwrap();
        let t2 = 600.0 * 2f64.to_radians().tan();
        assert!(
            (p[0] - (320.0 - t2)).abs() < 0.1 && (p[1] - 160.0).abs() < 0.1,
            "{p:?}"
        );
        // The static point at the centre: the axes only permuted.
        let level = body_to_camera(&Camera {
            static_point: [320.0, 180.0],
            ..test_camera()
        });
        let permuted = nalgebra::Matrix3::new(0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0);
        assert!((level - permuted).abs().max() < 1e-12);
    }

    #[test]
    fn the_telemetry_pose_puts_the_landing_point_where_the_camera_sees_it() {
        // A runway heading east from (0, 0); the aircraft 1000 m short of the
        // landing point on the centre line, 52.4 m up, level.
        let gp = |lat: f64, lon: f64| GeoPoint {
            lat,
            lon,
            alt_m: 0.0,
        };
        let m_per_deg = 111_320.0;
        let runway = Runway {
            name: "T".into(),
            threshold: gp(0.0, -300.0 / m_per_deg),
            end: gp(0.0, 1700.0 / m_per_deg),
            landing_point: gp(0.0, 0.0),
            width_m: 45.0,
            length_m: 2000.0,
            heading_deg: 90.0,
        };
        let at = |heading_deg: f64| TelemetrySample {
            lon_deg: -1000.0 / m_per_deg,
            alt_m: 52.4,
            ..sample_at(heading_deg, 0.0, 0.0)
        };
        let level = Camera {
            static_point: [320.0, 180.0],
            ..test_camera()
        };
        let down = (52.4f64 / 1000.0).atan().tan();
        let pose = telemetry_pose(&level, &runway, &at(90.0)).unwrap();
        let n = pose.project([0.0, 0.0]).unwrap();
        assert!(n[0].abs() < 1e-3 && (n[1] - down).abs() < 1e-3, "{n:?}");
        // The far end lies on the centre column, above the landing point.
        let far = pose.project([1700.0, 0.0]).unwrap();
        assert!(far[0].abs() < 1e-3 && far[1] < n[1], "{far:?}");
        // The left edge (y > 0) is on the left of the image.
        assert!(pose.project([0.0, 22.5]).unwrap()[0] < 0.0);
        // Heading 2° to the right puts the landing point 2° to the left.
        let turned = telemetry_pose(&level, &runway, &at(92.0)).unwrap();
        let t = turned.project([0.0, 0.0]).unwrap();
        assert!((t[0] + 2f64.to_radians().tan()).abs() < 2e-3, "{t:?}");
        // A camera pitched down (static point above the centre) sees it higher.
        let pitched = telemetry_pose(&test_camera(), &runway, &at(90.0)).unwrap();
        assert!(pitched.project([0.0, 0.0]).unwrap()[1] < n[1] - 0.02);
    }

    #[test]
    fn only_matches_beside_the_runway_support_it() {
        // Runway box 40..60 x 40..80 in the reference; half its size around it counts.
        let corners: Quad = [[40.0, 80.0], [40.0, 40.0], [60.0, 40.0], [60.0, 80.0]];
        let src = [
            [50.0, 60.0],
            [32.0, 25.0],
            [69.0, 99.0],
            [29.0, 60.0],
            [5.0, 5.0],
            [50.0, 61.0],
        ];
        let inliers = [true, true, true, true, true, false];
        // Inside, on the grown edge (30..70 x 20..100) twice; outside twice; one outlier.
        assert_eq!(runway_support(&src, &inliers, &corners, None), 3);
        // Through a keyframe's map (a shift by 100 px), the same points moved alike.
        let shift: M3 = [[1.0, 0.0, 100.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let moved: Vec<[f64; 2]> = src.iter().map(|p| [p[0] + 100.0, p[1]]).collect();
        assert_eq!(runway_support(&moved, &inliers, &corners, Some(&shift)), 3);
        assert!(check_roll(&[[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]).is_err());
        assert!(check_roll(&[[0.9, -0.1, 0.0], [0.1, 0.9, 0.0], [0.0, 0.0, 1.0]]).is_ok());
    }

    #[test]
    fn wrap() {
        assert_eq!(wrap_deg(350.0), -10.0);
        assert_eq!(wrap_deg(-350.0), 10.0);
        assert_eq!(wrap_deg(5.0), 5.0);
    }

    #[test]
    fn scale_change_either_way_beyond_the_limit() {
        let a = [0.0, 0.0, 100.0, 100.0];
        assert!(!scale_changed(&a, &[10.0, 10.0, 120.0, 120.0], 1.25));
        assert!(scale_changed(&a, &[0.0, 0.0, 130.0, 130.0], 1.25));
        assert!(scale_changed(&a, &[0.0, 0.0, 70.0, 70.0], 1.25));
        // 1 disables the test.
        assert!(!scale_changed(&a, &[0.0, 0.0, 300.0, 300.0], 1.0));
    }

    #[test]
    fn the_flight_path_point_is_the_static_point_moved_by_the_crab() {
        let cam = test_camera();
        let with = |track: Option<f64>, speed: Option<f64>| TelemetrySample {
            track_deg: track,
            ground_speed_mps: speed,
            ..sample_at(90.0, 0.0, 0.0)
        };
        // Tracking 5° right of the heading: the aircraft moves towards a point
        // 600 px · tan 5° right of the static point.
        let p = flight_path_point(&cam, 20.0, Some(&with(Some(95.0), Some(30.0)))).unwrap();
        assert!((p[0] - (320.0 + 600.0 * 5f64.to_radians().tan())).abs() < 1e-9);
        assert_eq!(p[1], 160.0);
        // Across north: heading 358°, track 3° is 5° right too.
        let north = TelemetrySample {
            heading_deg: 358.0,
            ..with(Some(3.0), Some(30.0))
        };
        let q = flight_path_point(&cam, 20.0, Some(&north)).unwrap();
        assert!((q[0] - p[0]).abs() < 1e-9);
        // No track, too slow to have one, a crab beyond the limit, no telemetry.
        assert!(flight_path_point(&cam, 20.0, Some(&with(None, Some(30.0)))).is_none());
        assert!(flight_path_point(&cam, 20.0, Some(&with(Some(95.0), Some(2.0)))).is_none());
        assert!(flight_path_point(&cam, 4.0, Some(&with(Some(95.0), Some(30.0)))).is_none());
        assert!(flight_path_point(&cam, 20.0, None).is_none());
    }

    #[test]
    fn boxes_expand_about_the_focus() {
        let b = [110.0, 100.0, 130.0, 120.0];
        let e = expand_about(&b, [100.0, 90.0], 2.0);
        // Sides and near (bottom) edge move out from the focus; the far (top) edge stays.
        assert_eq!(e, [120.0, 100.0, 160.0, 150.0]);
        assert_eq!(expand_about(&b, [0.0, 0.0], f64::NAN), b);
    }

    #[test]
    fn refused_detections_corroborate_in_the_frame_of_the_track() {
        let track0 = [100.0, 100.0, 140.0, 140.0];
        let det0 = [200.0, 100.0, 240.0, 140.0];
        // The same runway a frame later, the whole view having moved 15 px
        // right (track and detection alike): they agree.
        let track1 = [115.0, 100.0, 155.0, 140.0];
        let det1 = [215.0, 101.0, 255.0, 141.0];
        assert!(corroborates((det0, track0), (det1, track1), 0.5));
        // Without the track's motion taken out, 15 px on a 40 px box is too far.
        assert!(!corroborates((det0, track0), (det1, track0), 0.5));
        // A detection somewhere else entirely does not confirm the first.
        let elsewhere = [20.0, 200.0, 60.0, 240.0];
        assert!(!corroborates((det0, track0), (elsewhere, track1), 0.5));
    }

    #[test]
    fn composed_maps_chain_and_keep_the_sign_of_w() {
        // Translation by (5, 0) then scale by 2: (1, 1) -> (6, 1) -> (12, 2).
        let t = [[1.0, 0.0, 5.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let s = [[2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 1.0]];
        let m = compose(&s, &t);
        let (p, w) = apply_homography(&m, [1.0, 1.0]).unwrap();
        assert!((p[0] - 12.0).abs() < 1e-9 && (p[1] - 2.0).abs() < 1e-9);
        assert!(w > 0.0);
        let neg = [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];
        let (_, w2) = apply_homography(&compose(&neg, &t), [1.0, 1.0]).unwrap();
        assert!(w2 < 0.0);
    }

    #[test]
    fn polygons_clip_where_the_function_is_positive() {
        let sq = [[0.0, 0.0], [0.0, 10.0], [10.0, 10.0], [10.0, 0.0]];
        // Keep y > 4: a rectangle 10 wide, 6 high.
        let c = clip_polygon(&sq, |p| p[1] - 4.0);
        assert_eq!(c.len(), 4);
        assert!((crate::geometry::signed_area(&c).abs() - 60.0).abs() < 1e-9);
        // Cutting one corner off gives a pentagon.
        assert_eq!(clip_polygon(&sq, |p| 15.0 - p[0] - p[1]).len(), 5);
        assert_eq!(clip_polygon(&sq, |p| p[1] - 20.0).len(), 0);
        assert_eq!(clip_polygon(&sq, |p| p[1] + 1.0), sq.to_vec());
    }

    #[test]
    fn polygon_behind_the_camera_is_clipped() {
        // A homography whose horizon (w = 0) is the line y = 100 in the reference:
        // w = 1 - y/100, so y < 100 is in front.
        let h = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -0.01, 1.0]];
        let q = [[0.0, 150.0], [0.0, 0.0], [50.0, 0.0], [50.0, 150.0]];
        let (clip, mapped, all) = map_polygon(&h, &q, 1.0).unwrap();
        assert!(!all);
        assert_eq!(clip.len(), 4);
        assert!(clip.iter().all(|p| p[1] < 100.0));
        assert!(mapped.iter().all(|p| p[0].is_finite() && p[1].is_finite()));
        let (_, _, all2) = map_polygon(
            &h,
            &[[0.0, 50.0], [0.0, 0.0], [50.0, 0.0], [50.0, 50.0]],
            1.0,
        )
        .unwrap();
        assert!(all2);
        // Entirely behind: nothing to map.
        assert!(map_polygon(
            &h,
            &[[0.0, 250.0], [0.0, 150.0], [50.0, 150.0], [50.0, 250.0]],
            1.0
        )
        .is_none());
    }
}
