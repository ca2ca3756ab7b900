//! glidepath-sim: a synthetic runway-approach renderer with exact truth.
//!
//! It stands in for the flight simulator of the seed paper: a seeded world
//! (runway with ICAO markings, airfield, countryside) is rendered through a
//! pinhole camera fixed to the airframe along a flight profile, under a
//! weather, and written as a scenario directory in the `FORMATS.md` layout,
//! with the exact truth of every frame.

mod camera;
mod glyphs;
mod materials;
mod output;
mod render;
mod rng;
mod scene;
mod texture;
mod traj;
mod truth;

pub use camera::{body_to_world, camera_to_body, mat_t_vec, mat_vec, Mat3, Pose, View};
pub use materials::{find_texture_dir, MaterialBank, TextureError, Textures, TEXTURES_ENV};
pub use output::{
    encode_jpeg, reference_distances, render_references, render_scenario, render_scenario_in,
    render_suite, suite_plan, truth_of, FrameTruth, SuiteEntry,
};
pub use render::{
    render_buffer, render_frame, scene_lights, to_image, FrameSpec, Light, Weather, WeatherParams,
};
pub use scene::{designator_of, RunwayGeom, Scene, SceneDetail, SceneStyle};
pub use traj::{
    on_track, Flight, Profile, State, AOA_DEG, CAMERA_HEIGHT_M, GLIDE_DEG, NOMINAL_SPEED_MPS,
};
pub use truth::{image_polygon, image_runway, polygon_area, ImageRunway};

use glidepath_io::{Camera, Runway};

/// An error while simulating.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A configuration value is out of range.
    #[error("invalid configuration: {0}")]
    Config(String),
    /// The given runway description cannot be used.
    #[error("runway: {0}")]
    Runway(String),
    /// Writing an output file failed.
    #[error("{path}: {message}")]
    Write {
        /// The file.
        path: std::path::PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The texture tiles cannot be used.
    #[error("textures: {0}")]
    Texture(#[from] TextureError),
    /// Reading or writing a scenario file failed.
    #[error(transparent)]
    Io(#[from] glidepath_io::IoError),
}

/// Everything that defines one simulated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Flight profile.
    pub profile: Profile,
    /// Weather and light.
    pub weather: Weather,
    /// Seed of the trajectory, turbulence and noise; also of the world unless `scene_seed` is set.
    pub seed: u64,
    /// Seed of the world (runway, airfield, countryside); `None` = `seed`.
    pub scene_seed: Option<u64>,
    /// Number of frames.
    pub frames: usize,
    /// Frame rate, frames per second. The whole profile is flown in
    /// `(frames - 1) / fps` seconds, so the ground speed follows from both
    /// (about 34 m/s for the nominal profile at 200 frames and 5 fps).
    pub fps: f64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Horizontal field of view, degrees.
    pub hfov_deg: f64,
    /// Camera mount pitch below the body axis, degrees.
    pub mount_deg: f64,
    /// A real runway to place in the world; `None` = a seeded one.
    pub runway: Option<Runway>,
    /// Also render `refs/` from a prior flight.
    pub refs: bool,
    /// Write PNG frames instead of JPEG.
    pub png: bool,
    /// Texture detail.
    pub detail: SceneDetail,
    /// Where the real surface textures come from.
    pub textures: Textures,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            profile: Profile::Nominal,
            weather: Weather::Clear,
            seed: 1,
            scene_seed: None,
            frames: 200,
            fps: 5.0,
            width: 1280,
            height: 720,
            hfov_deg: 56.0,
            mount_deg: 5.0,
            runway: None,
            refs: false,
            png: false,
            detail: SceneDetail::default(),
            textures: Textures::Auto,
        }
    }
}

impl SimConfig {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), SimError> {
        if self.frames < 2 || self.frames > 100_000 {
            return Err(SimError::Config(format!(
                "frames {} out of range (2..=100000)",
                self.frames
            )));
        }
        if !(self.fps > 0.0 && self.fps <= 1000.0) {
            return Err(SimError::Config(format!(
                "fps {} out of range (0..1000]",
                self.fps
            )));
        }
        if self.width < 16 || self.height < 16 || self.width > 8192 || self.height > 8192 {
            return Err(SimError::Config(format!(
                "size {}x{} out of range (16..8192)",
                self.width, self.height
            )));
        }
        if !(self.hfov_deg > 5.0 && self.hfov_deg < 150.0) {
            return Err(SimError::Config(format!(
                "hfov {} out of range (5..150)",
                self.hfov_deg
            )));
        }
        if !(self.mount_deg > -30.0 && self.mount_deg < 45.0) {
            return Err(SimError::Config(format!(
                "mount angle {} out of range (-30..45)",
                self.mount_deg
            )));
        }
        Ok(())
    }

    /// The world seed.
    pub fn world_seed(&self) -> u64 {
        self.scene_seed.unwrap_or(self.seed)
    }

    /// Flight duration, seconds.
    pub fn duration(&self) -> f64 {
        (self.frames.saturating_sub(1)) as f64 / self.fps
    }

    /// The camera model (`camera.json`). The static point is where the
    /// velocity vector points in steady flight: the angle of attack below the nose.
    pub fn camera(&self) -> Camera {
        let f = self.width as f64 / 2.0 / (self.hfov_deg.to_radians() / 2.0).tan();
        let cx = self.width as f64 / 2.0;
        let cy = self.height as f64 / 2.0;
        Camera {
            width: self.width,
            height: self.height,
            fx: f,
            fy: f,
            cx,
            cy,
            static_point: [cx, cy - f * (self.mount_deg - AOA_DEG).to_radians().tan()],
            distortion: None,
        }
    }

    /// The runway geometry of this configuration.
    pub fn runway_geom(&self) -> Result<RunwayGeom, SimError> {
        match &self.runway {
            Some(r) => RunwayGeom::from_runway(r).map_err(SimError::Runway),
            None => Ok(RunwayGeom::seeded(self.world_seed())),
        }
    }

    /// Builds the world of this configuration.
    pub fn build_scene(&self) -> Result<Scene, SimError> {
        let bank = MaterialBank::load(&self.textures)?;
        Ok(Scene::build_with(
            self.runway_geom()?,
            self.world_seed(),
            SceneStyle::Textured,
            self.detail,
            &bank,
        ))
    }

    /// The scenario label: `difficult` for haze, fog, rain, dusk and night,
    /// else `crosswind` for the crosswind profile, else `clear`.
    pub fn label(&self) -> &'static str {
        if self.weather != Weather::Clear {
            "difficult"
        } else if self.profile == Profile::Crosswind {
            "crosswind"
        } else {
            "clear"
        }
    }
}
