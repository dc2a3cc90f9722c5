//! Camera observations of a HalfFold episode: the paper's perception pipeline (SPEC §3) on top
//! of the [`camera`](crate::camera) module.
//!
//! A [`Perceiver`] is made at reset from a [`HalfFold`]. It renders the calibrated RGB-D
//! cameras of its [`PerceptionConfig`], back-projects the cloth mask into a point cloud, fits a
//! polygon to the cloth outline (4 vertices for rectangles, 7 for pants), takes the fold segment
//! from the projected pick and place and labels the cloth upper (the part holding the pick, not
//! the place) and bottom: the t = 0 segmentation. Each particle takes the label of the mask it
//! falls in, and from then on an ideal tracker follows particle identity (the renderer's id
//! buffer); a [`LabelNoise`] model stands for tracker errors near the upper/bottom boundary.
//! Every step, [`Perceiver::observe`] produces, for one [`ObsMode`]:
//!
//! * `camera`: the merged, outlier-filtered, voxel-downsampled cloud with per-point labels
//!   (a voxel takes its points' majority label), padded to `max_points` with a validity mask;
//! * `camera_nolabel`: the same cloud without labels (-1), for AdaFold-NL;
//! * `rgbd`: the depth and RGB images of every camera (and the labelled cloud).
//!
//! Only what a camera sees enters the cloud: the bottom layer covered by the fold is absent.
//! The IoU estimate ([`Perceiver::estimated_iou`]) compares the observed upper points with the
//! bottom part of the t = 0 cloud (the bottom half is occluded later, so like the paper the
//! reference is frozen at t = 0); without labels, points are split by the fold line.
//!
//! All randomness (depth noise, label noise) comes from one ChaCha8 stream seeded at
//! construction; the whole state is `Clone + Serialize + Deserialize`, so it can travel with the
//! env snapshot and replays are bit-identical.
//!
//! ```
//! use halffold_env::prelude::*;
//! use halffold_env::perception::{ObsMode, PerceptionConfig, Perceiver};
//! let mut env = HalfFold::new(EnvConfig::default()).unwrap();
//! env.reset(Some(0), &ResetOptions::default()).unwrap();
//! let mut perceiver = Perceiver::new(&env, PerceptionConfig::default(), 0).unwrap();
//! env.step([0.0, -0.02, 0.02]).unwrap();
//! let obs = perceiver.observe(&env, ObsMode::Camera).unwrap();
//! assert_eq!(obs.cloud.points.len(), 1024);
//! assert!((perceiver.estimated_iou() - env.iou()).abs() < 0.2);
//! ```

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::camera::{
    add_depth_noise, estimate_fold_iou, render_into, Camera, CameraError, ClothScene, CloudPoint, FoldLine, Frame, InitialSegmentation,
    LabelNoise, LabelNoiseModel, PaddedCloud, Pipeline, PolygonFitOptions, RenderOptions, Surface, UNLABELLED,
};
use crate::error::{Error, Result};
use crate::task::HalfFold;

/// What the agent observes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ObsMode {
    /// The labelled point cloud (AdaFold).
    #[serde(rename = "camera")]
    Camera,
    /// The same cloud without labels (AdaFold-NL).
    #[serde(rename = "camera_nolabel")]
    CameraNoLabel,
    /// Depth and RGB images of every camera (plus the labelled cloud).
    #[serde(rename = "rgbd")]
    Rgbd,
}

impl ObsMode {
    /// Every camera mode.
    pub const ALL: [ObsMode; 3] = [ObsMode::Camera, ObsMode::CameraNoLabel, ObsMode::Rgbd];

    /// The mode's name as `obs_mode` spells it.
    pub fn name(self) -> &'static str {
        match self {
            ObsMode::Camera => "camera",
            ObsMode::CameraNoLabel => "camera_nolabel",
            ObsMode::Rgbd => "rgbd",
        }
    }

    /// Parses `camera`, `camera_nolabel` or `rgbd`.
    pub fn parse(name: &str) -> Result<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name).ok_or_else(|| {
            Error::config("obs_mode", format!("must be one of camera, camera_nolabel, rgbd; got {name:?}"))
        })
    }

    /// Whether the cloud carries labels in this mode.
    pub fn labelled(self) -> bool {
        !matches!(self, ObsMode::CameraNoLabel)
    }
}

/// The stream of the perceiver's generator that noises the depth images' non-cloth pixels (the
/// cloud and label noise draw from stream 0).
const IMAGE_NOISE_STREAM: u64 = 1;

/// The tracker-error model of the "noisy tracker" results: within 2 cm of the upper/bottom
/// boundary, 30% of the particles take the wrong label in each observation.
pub const NOISY_TRACKER: LabelNoise = LabelNoise { boundary_distance: 0.02, flip_probability: 0.3 };

/// Settings of the camera observation. Missing fields take their defaults, unknown fields are
/// errors and [`PerceptionConfig::validate`] names the first field out of range
/// (`perception.<field>`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PerceptionConfig {
    /// Calibrated cameras, 1 to 8 (default [`Camera::default_pair`]: two 320x240, 60° cameras on
    /// opposite sides of the fold line, index 0 on the place side = "front", 1 on the pick side
    /// = "back").
    pub cameras: Vec<Camera>,
    /// Voxel side of the downsampling in metres, [0, 0.1] (default 0.008; 0 keeps every pixel).
    pub voxel_size: f32,
    /// Standard deviation of Gaussian depth noise in metres, [0, 0.05] (default 0): along each
    /// pixel's ray, in the cloud and in the `rgbd` depth images alike.
    pub depth_noise_std: f32,
    /// Neighbour radius of the outlier filter in metres, (0, 0.1] (default 0.01).
    pub outlier_radius: f32,
    /// Points with fewer neighbours within `outlier_radius` are dropped, 0..=64 (default 4; 0
    /// disables the filter).
    pub outlier_min_neighbours: usize,
    /// Size of the padded cloud, 1..=65536 (default 1024). Larger clouds keep an evenly strided
    /// subset and report the rest in [`CameraObservation::dropped`].
    pub max_points: usize,
    /// Tracker errors (default `None`: the ideal tracker). See [`NOISY_TRACKER`].
    pub label_noise: Option<LabelNoise>,
    /// Vertices of the t = 0 polygon fit, 3..=64 (default `None`: the number of vertices of the
    /// cloth's outline, i.e. 7 for pants, and 4 for rectangles).
    pub polygon_vertices: Option<usize>,
    /// Options of the polygon fit (`cell` in (0, 0.05] m, `closing` 0..=16 cells).
    pub polygon_fit: PolygonFitOptions,
    /// Renderer options (table extent, gripper radius); `rgb` is set by the mode.
    pub render: RenderOptions,
    /// Cell of the occupancy grid of the IoU estimate in metres, (0, 0.1] (default 0.01, like
    /// the ground-truth metric).
    pub iou_cell: f32,
}

impl Default for PerceptionConfig {
    fn default() -> Self {
        Self {
            cameras: Camera::default_pair().to_vec(),
            voxel_size: 0.008,
            depth_noise_std: 0.0,
            outlier_radius: 0.01,
            outlier_min_neighbours: 4,
            max_points: crate::camera::cloud::DEFAULT_MAX_POINTS,
            label_noise: None,
            polygon_vertices: None,
            polygon_fit: PolygonFitOptions::default(),
            render: RenderOptions::default(),
            iou_cell: 0.01,
        }
    }
}

fn range_err(field: &str, v: impl std::fmt::Display, range: &str) -> Error {
    Error::config(format!("perception.{field}"), format!("must be in {range}, got {v}"))
}

fn check_f32(field: &str, v: f32, lo: f32, hi: f32, lo_open: bool) -> Result<()> {
    let ok = v.is_finite() && v <= hi && if lo_open { v > lo } else { v >= lo };
    if ok {
        Ok(())
    } else {
        let range = if lo_open { format!("({lo}, {hi}]") } else { format!("[{lo}, {hi}]") };
        Err(range_err(field, v, &range))
    }
}

/// A camera-module error as the crate's error, the field prefixed by `prefix`.
fn camera_error(prefix: &str, e: CameraError) -> Error {
    match e {
        CameraError::InvalidCamera { field, reason }
        | CameraError::InvalidInput { field, reason }
        | CameraError::InvalidOption { field, reason } => Error::config(format!("{prefix}.{field}"), reason),
    }
}

impl PerceptionConfig {
    /// Largest number of cameras.
    pub const MAX_CAMERAS: usize = 8;

    /// The same settings with only the cameras at `indices` (e.g. `&[0]` = front only).
    pub fn with_cameras(&self, indices: &[usize]) -> Self {
        let mut c = self.clone();
        c.cameras = indices.iter().filter_map(|&i| self.cameras.get(i).copied()).collect();
        c
    }

    /// Parses a JSON config (missing fields default, unknown fields are errors) and validates it.
    pub fn from_json(json: &str) -> Result<Self> {
        let c: Self = serde_json::from_str(json)
            .map_err(|e| Error::Parse { what: "perception config", message: e.to_string() })?;
        c.validate()?;
        Ok(c)
    }

    /// Checks every range; the error names the field, e.g. `perception.cameras[1].intrinsics.fx`.
    pub fn validate(&self) -> Result<()> {
        if self.cameras.is_empty() || self.cameras.len() > Self::MAX_CAMERAS {
            return Err(range_err("cameras", format!("{} cameras", self.cameras.len()), "1..=8 cameras"));
        }
        for (i, cam) in self.cameras.iter().enumerate() {
            cam.validate().map_err(|e| camera_error(&format!("perception.cameras[{i}]"), e))?;
        }
        check_f32("voxel_size", self.voxel_size, 0.0, 0.1, false)?;
        check_f32("depth_noise_std", self.depth_noise_std, 0.0, 0.05, false)?;
        check_f32("outlier_radius", self.outlier_radius, 0.0, 0.1, true)?;
        if self.outlier_min_neighbours > 64 {
            return Err(range_err("outlier_min_neighbours", self.outlier_min_neighbours, "0..=64"));
        }
        if !(1..=65536).contains(&self.max_points) {
            return Err(range_err("max_points", self.max_points, "1..=65536"));
        }
        if let Some(n) = self.label_noise {
            check_f32("label_noise.boundary_distance", n.boundary_distance, 0.0, 1.0, false)?;
            check_f32("label_noise.flip_probability", n.flip_probability, 0.0, 1.0, false)?;
        }
        if let Some(v) = self.polygon_vertices {
            if !(3..=64).contains(&v) {
                return Err(range_err("polygon_vertices", v, "3..=64"));
            }
        }
        check_f32("polygon_fit.cell", self.polygon_fit.cell, 0.0, 0.05, true)?;
        if self.polygon_fit.closing > 16 {
            return Err(range_err("polygon_fit.closing", self.polygon_fit.closing, "0..=16"));
        }
        check_f32("render.table_half_extent", self.render.table_half_extent, 0.0, 10.0, false)?;
        check_f32("render.gripper_radius", self.render.gripper_radius, 0.0, 0.2, true)?;
        check_f32("iou_cell", self.iou_cell, 0.0, 0.1, true)?;
        Ok(())
    }

    fn render_options(&self, rgb: bool) -> RenderOptions {
        RenderOptions { rgb, ..self.render }
    }

    /// The capture pipeline these settings describe (colour rendered when `rgb`).
    pub(crate) fn pipeline(&self, rgb: bool) -> Pipeline<'_> {
        Pipeline {
            cameras: &self.cameras,
            render: self.render_options(rgb),
            depth_noise_std: self.depth_noise_std,
            outlier_radius: self.outlier_radius,
            outlier_min_neighbours: self.outlier_min_neighbours,
            voxel_size: self.voxel_size,
        }
    }
}

/// Images of one camera, row-major.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraImages {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Depth (camera-frame z, metres), `height x width`; 0 where nothing is seen (like a
    /// RealSense's invalid pixels).
    pub depth: Vec<f32>,
    /// RGB, `height x width x 3`: table grey, upper half orange, bottom half blue (both faces,
    /// shaded by their angle to the view), gripper dark grey, background near-black.
    pub rgb: Vec<u8>,
}

/// One camera observation; every array has a fixed shape for a given config.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraObservation {
    /// The cloud padded to `max_points`: labels 1 upper / 0 bottom, or -1 when unlabelled and
    /// in the padding; `valid` marks real points.
    pub cloud: PaddedCloud,
    /// Points of the cloud that did not fit in `max_points` (also `cloud.dropped`).
    pub dropped: usize,
    /// Points of the cloud before padding.
    pub points: usize,
    /// One entry per camera in [`ObsMode::Rgbd`], else `None`.
    pub images: Option<Vec<CameraImages>>,
}

/// An RGB image (`height x width x 3`, row-major), for `render_mode = "rgb_array"`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct RgbImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixels.
    pub data: Vec<u8>,
}

/// The serialisable state of a [`Perceiver`]: config, the t = 0 segmentation, the tracker's
/// labels, the IoU references, the random stream and the last observed cloud.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PerceiverState {
    /// The settings.
    pub config: PerceptionConfig,
    /// The t = 0 segmentation (fitted polygon, fold line and segment).
    pub segmentation: InitialSegmentation,
    /// Pick position at t = 0 (the grasped particle).
    pub pick: [f32; 3],
    /// Place position.
    pub place: [f32; 3],
    /// Particle positions at t = 0 (the label-noise band is defined on them).
    pub initial_positions: Vec<[f32; 3]>,
    /// The tracker's per-particle labels, from the t = 0 masks (1 upper, 0 bottom).
    pub particle_labels: Vec<u8>,
    /// Table-plane positions of the t = 0 cloud's bottom-labelled points: the labelled IoU
    /// estimate's reference.
    pub bottom_reference: Vec<[f32; 2]>,
    /// Table-plane positions of the t = 0 cloud's points on the place side of the fold line:
    /// the unlabelled estimate's reference.
    pub bottom_reference_nolabel: Vec<[f32; 2]>,
    /// The stream of depth and label noise.
    pub rng: ChaCha8Rng,
    /// The last observed cloud (t = 0's labelled one after construction).
    pub last: PaddedCloud,
}

/// Camera observations of one episode; see the [module docs](self).
#[derive(Debug, Serialize, Deserialize)]
#[serde(try_from = "PerceiverState", into = "PerceiverState")]
pub struct Perceiver {
    state: PerceiverState,
    noise: Option<LabelNoiseModel>,
    frames: Vec<Frame>,
    points: Vec<CloudPoint>,
}

impl Clone for Perceiver {
    fn clone(&self) -> Self {
        Self { state: self.state.clone(), noise: self.noise.clone(), frames: Vec::new(), points: Vec::new() }
    }
}

impl PartialEq for Perceiver {
    fn eq(&self, other: &Self) -> bool {
        self.state == other.state
    }
}

impl From<Perceiver> for PerceiverState {
    fn from(p: Perceiver) -> Self {
        p.state
    }
}

impl TryFrom<PerceiverState> for Perceiver {
    type Error = Error;
    fn try_from(state: PerceiverState) -> Result<Self> {
        Perceiver::from_state(state)
    }
}

fn scene(env: &HalfFold) -> ClothScene<'_> {
    ClothScene {
        positions: env.positions(),
        triangles: &env.mesh().triangles,
        labels: env.labels(),
        gripper: Some(env.gripper()),
    }
}

impl Perceiver {
    /// Runs the t = 0 segmentation on the env as reset and sets up the tracker. `seed` seeds
    /// the depth and label noise of the episode.
    ///
    /// Errors: the config's (naming the field), or `perception.points` when the cameras see too
    /// little of the cloth to fit its outline.
    pub fn new(env: &HalfFold, config: PerceptionConfig, seed: u64) -> Result<Self> {
        config.validate()?;
        let mut p = Self {
            state: PerceiverState {
                config,
                segmentation: InitialSegmentation {
                    polygon: vec![],
                    fold_line: FoldLine { origin: [0.0; 2], normal: [0.0, 1.0] },
                    fold_segment: None,
                    tolerance: 0.0,
                },
                pick: [0.0; 3],
                place: [0.0; 3],
                initial_positions: vec![],
                particle_labels: vec![],
                bottom_reference: vec![],
                bottom_reference_nolabel: vec![],
                rng: ChaCha8Rng::seed_from_u64(seed),
                last: PaddedCloud::from_points(&[], 1),
            },
            noise: None,
            frames: Vec::new(),
            points: Vec::new(),
        };
        p.reset(env, seed)?;
        Ok(p)
    }

    /// Starts a new episode with the same config (reusing the image buffers).
    pub fn reset(&mut self, env: &HalfFold, seed: u64) -> Result<()> {
        let s = &mut self.state;
        s.rng = ChaCha8Rng::seed_from_u64(seed);
        let cfg = s.config.clone();
        let positions = env.positions();
        s.pick = positions[env.pick_index()];
        s.place = env.place();
        s.initial_positions = positions.to_vec();

        // t = 0: the cloth mask of every camera, back-projected (with depth noise) and filtered.
        // The segmentation image is taken without the gripper (as before the robot reaches the
        // corner): the gripper sphere would hide the grasped corner and bevel the polygon.
        let scene = ClothScene { gripper: None, ..scene(env) };
        let pipeline = cfg.pipeline(false);
        let mut dense = std::mem::take(&mut self.points);
        dense.clear();
        pipeline
            .views(&scene, None, &mut self.state.rng, &mut self.frames, &mut dense)
            .map_err(|e| camera_error("perception", e))?;
        let s = &mut self.state;
        dense = pipeline.filter(dense).map_err(|e| camera_error("perception", e))?;
        // Polygon fitted to the outline, fold segment from the projected pick and place.
        let vertices =
            cfg.polygon_vertices.or_else(|| env.config().cloth.polygon.as_ref().map(|p| p.len())).unwrap_or(4);
        let xy: Vec<[f32; 2]> = dense.iter().map(|p| [p.position[0], p.position[1]]).collect();
        s.segmentation = InitialSegmentation::fit(&xy, s.pick, s.place, vertices, &cfg.polygon_fit)
            .map_err(|e| camera_error("perception", e))?;
        // Each particle takes the label of the mask it lies in: the cloth mask is split by the
        // fold segment, upper on the pick side (a particle on the fold line itself, within a
        // thousandth of the lattice spacing, stays bottom, like the metric's split). Every
        // particle is cloth, so the polygon only places the segment; gating by it would drop
        // particles its corners cut off.
        let spacing = env.mesh().spacing;
        let tol = 1e-3 * spacing[0].min(spacing[1]);
        let line = s.segmentation.fold_line;
        s.particle_labels = positions.iter().map(|p| u8::from(line.signed_distance([p[0], p[1]]) > tol)).collect();
        self.noise = match cfg.label_noise {
            Some(n) => Some(
                LabelNoiseModel::new(&s.initial_positions, &s.particle_labels, n)
                    .map_err(|e| camera_error("perception.label_noise", e))?,
            ),
            None => None,
        };
        // The t = 0 cloud, labelled by the segmentation: its bottom part is the IoU reference.
        for p in dense.iter_mut() {
            p.label = s.particle_labels[p.particle as usize] as i8;
        }
        dense = pipeline.downsample(dense).map_err(|e| camera_error("perception", e))?;
        let line = s.segmentation.fold_line;
        s.bottom_reference = dense.iter().filter(|p| p.label == 0).map(|p| [p.position[0], p.position[1]]).collect();
        s.bottom_reference_nolabel =
            dense.iter().map(|p| [p.position[0], p.position[1]]).filter(|q| line.signed_distance(*q) <= 0.0).collect();
        s.last = PaddedCloud::from_points(&dense, cfg.max_points);
        dense.clear();
        self.points = dense;
        Ok(())
    }

    /// Rebuilds a perceiver from its state (e.g. from a snapshot).
    pub fn from_state(state: PerceiverState) -> Result<Self> {
        state.config.validate()?;
        let n = state.initial_positions.len();
        if state.particle_labels.len() != n {
            return Err(Error::InvalidSnapshot(format!(
                "perception state has {} labels for {n} particles",
                state.particle_labels.len()
            )));
        }
        let noise = match state.config.label_noise {
            Some(cfg) => Some(
                LabelNoiseModel::new(&state.initial_positions, &state.particle_labels, cfg)
                    .map_err(|e| camera_error("perception.label_noise", e))?,
            ),
            None => None,
        };
        Ok(Self { state, noise, frames: Vec::new(), points: Vec::new() })
    }

    /// The whole state (serialisable; [`Perceiver::from_state`] restores it).
    pub fn state(&self) -> &PerceiverState {
        &self.state
    }

    /// The state as bytes (bincode).
    pub fn to_bytes(&self) -> Vec<u8> {
        bincode::serialize(&self.state).expect("perception states always serialise")
    }

    /// A perceiver from [`Perceiver::to_bytes`].
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let state: PerceiverState = bincode::deserialize(bytes)
            .map_err(|e| Error::Parse { what: "perception state", message: e.to_string() })?;
        Self::from_state(state)
    }

    /// The settings.
    pub fn config(&self) -> &PerceptionConfig {
        &self.state.config
    }

    /// The t = 0 segmentation.
    pub fn segmentation(&self) -> &InitialSegmentation {
        &self.state.segmentation
    }

    /// The tracker's per-particle labels (from the t = 0 masks).
    pub fn particle_labels(&self) -> &[u8] {
        &self.state.particle_labels
    }

    /// The labelled IoU reference: table-plane bottom points of the t = 0 cloud.
    pub fn bottom_reference(&self) -> &[[f32; 2]] {
        &self.state.bottom_reference
    }

    /// The last observed cloud.
    pub fn last_cloud(&self) -> &PaddedCloud {
        &self.state.last
    }

    /// One observation of the env's current state. Draws label noise (when configured and the
    /// mode is labelled) and then depth noise from the perceiver's stream.
    pub fn observe(&mut self, env: &HalfFold, mode: ObsMode) -> Result<CameraObservation> {
        let rgb = mode == ObsMode::Rgbd;
        let points = self.capture(env, mode.labelled(), rgb)?;
        let n = points.len();
        let cloud = PaddedCloud::from_points(&points, self.state.config.max_points);
        self.points = points;
        self.state.last = cloud.clone();
        let images = rgb.then(|| self.images());
        Ok(CameraObservation { dropped: cloud.dropped, points: n, cloud, images })
    }

    /// The depth and colour images of the last capture. The cloth pixels' depth carries the
    /// cloud's noise (the same draws); the other surfaces seen (table, gripper) get the same
    /// noise model from a side stream of the perceiver's, forked at its current position, so the
    /// images cost the cloud's stream nothing and the clouds of every mode stay alike.
    fn images(&mut self) -> Vec<CameraImages> {
        let std = self.state.config.depth_noise_std;
        let mut side = self.state.rng.clone();
        side.set_stream(IMAGE_NOISE_STREAM);
        self.frames
            .iter_mut()
            .map(|f| {
                // The std was validated with the config, so this cannot fail.
                let _ = add_depth_noise(f, std, &mut side, |s| matches!(s, Surface::Table | Surface::Gripper));
                CameraImages {
                    width: f.width,
                    height: f.height,
                    depth: f.depth.iter().map(|&d| if d.is_finite() { d } else { 0.0 }).collect(),
                    rgb: f.rgb.clone(),
                }
            })
            .collect()
    }

    /// The unpadded cloud (with the particle each point was seen on), labelled by the tracker
    /// when `labelled`; does not change [`Perceiver::last_cloud`]. Draws noise like
    /// [`Perceiver::observe`].
    pub fn capture_points(&mut self, env: &HalfFold, labelled: bool) -> Result<Vec<CloudPoint>> {
        let pts = self.capture(env, labelled, false)?;
        Ok(pts)
    }

    fn capture(&mut self, env: &HalfFold, labelled: bool, rgb: bool) -> Result<Vec<CloudPoint>> {
        let n = env.positions().len();
        if n != self.state.particle_labels.len() {
            return Err(Error::InvalidSnapshot(format!(
                "the perceiver was made for {} particles, the env has {n}",
                self.state.particle_labels.len()
            )));
        }
        let s = &mut self.state;
        let cfg = &s.config;
        let noisy;
        let labels: Option<&[u8]> = if !labelled {
            None
        } else if let Some(model) = &self.noise {
            noisy = model.sample(&mut s.rng);
            Some(&noisy)
        } else {
            Some(&s.particle_labels)
        };
        let points = std::mem::take(&mut self.points);
        cfg.pipeline(rgb)
            .capture(&scene(env), labels, &mut s.rng, &mut self.frames, points)
            .map_err(|e| camera_error("perception", e))
    }

    /// IoU estimate of the last observed cloud: [`Perceiver::estimate_iou`].
    pub fn estimated_iou(&self) -> f32 {
        self.estimate_iou(&self.state.last)
    }

    /// IoU estimate of a cloud: with labels, [`Perceiver::estimate_iou_labelled`]; when no valid
    /// point carries a label, [`Perceiver::estimate_iou_nolabel`].
    pub fn estimate_iou(&self, cloud: &PaddedCloud) -> f32 {
        let labelled = cloud.labels.iter().zip(&cloud.valid).any(|(l, v)| *v && *l != UNLABELLED);
        if labelled {
            self.estimate_iou_labelled(cloud)
        } else {
            self.estimate_iou_nolabel(cloud)
        }
    }

    /// AdaFold's estimate: occupancy IoU (cell `iou_cell`) of the upper-labelled points against
    /// the bottom part of the t = 0 cloud, in the table plane.
    pub fn estimate_iou_labelled(&self, cloud: &PaddedCloud) -> f32 {
        let upper: Vec<[f32; 2]> = valid_points(cloud).filter(|(_, l)| *l == 1).map(|(p, _)| [p[0], p[1]]).collect();
        self.iou_against(&upper, &self.state.bottom_reference)
    }

    /// The estimate without semantics: the points on the pick side of the fold line count as
    /// the upper half (labels are ignored), against the t = 0 cloud's place side.
    pub fn estimate_iou_nolabel(&self, cloud: &PaddedCloud) -> f32 {
        let line = self.state.segmentation.fold_line;
        let upper: Vec<[f32; 2]> =
            valid_points(cloud).map(|(p, _)| [p[0], p[1]]).filter(|q| line.signed_distance(*q) > 0.0).collect();
        self.iou_against(&upper, &self.state.bottom_reference_nolabel)
    }

    fn iou_against(&self, upper: &[[f32; 2]], reference: &[[f32; 2]]) -> f32 {
        // Inputs are finite and the cell validated, so this cannot fail; 0 if it ever did.
        estimate_fold_iou(upper, reference, self.state.config.iou_cell).unwrap_or(0.0)
    }

    /// An RGB picture for `render_mode = "rgb_array"`: every camera's view side by side, then a
    /// top-down panel of the last cloud (upper orange, bottom blue, unlabelled grey, the fitted
    /// t = 0 polygon in white, the fold line in green) as tall as the views.
    pub fn render_rgb(&mut self, env: &HalfFold) -> Result<RgbImage> {
        let cfg = self.state.config.clone();
        let scene = scene(env);
        let opts = cfg.render_options(true);
        self.frames.resize_with(cfg.cameras.len(), Frame::default);
        for (cam, frame) in cfg.cameras.iter().zip(self.frames.iter_mut()) {
            render_into(cam, &scene, &opts, frame).map_err(|e| camera_error("perception", e))?;
        }
        let height = self.frames.iter().map(|f| f.height).max().unwrap_or(1);
        let panel = height;
        let width = self.frames.iter().map(|f| f.width).sum::<u32>() + panel;
        let (w, h) = (width as usize, height as usize);
        let mut data = vec![0u8; 3 * w * h];
        let mut x0 = 0usize;
        for f in &self.frames {
            let fw = f.width as usize;
            for row in 0..f.height as usize {
                let src = &f.rgb[3 * row * fw..3 * (row + 1) * fw];
                data[3 * (row * w + x0)..3 * (row * w + x0 + fw)].copy_from_slice(src);
            }
            x0 += fw;
        }
        self.draw_cloud_panel(&mut data, w, x0, panel as usize);
        Ok(RgbImage { width, height, data })
    }

    fn draw_cloud_panel(&self, data: &mut [u8], w: usize, x0: usize, side: usize) {
        let s = &self.state;
        // A 0.4 m square around the t = 0 polygon's centre, +x right, +y up.
        let poly = &s.segmentation.polygon;
        let c = if poly.is_empty() {
            [0.0, 0.0]
        } else {
            let k = poly.len() as f32;
            [poly.iter().map(|p| p[0]).sum::<f32>() / k, poly.iter().map(|p| p[1]).sum::<f32>() / k]
        };
        let half = 0.2f32;
        let scale = side as f32 / (2.0 * half);
        let to_px = |x: f32, y: f32| -> Option<(usize, usize)> {
            let col = ((x - c[0] + half) * scale).floor();
            let row = ((c[1] + half - y) * scale).floor();
            (col >= 0.0 && row >= 0.0 && (col as usize) < side && (row as usize) < side)
                .then_some((col as usize, row as usize))
        };
        let mut put = |col: usize, row: usize, rgb: [u8; 3]| {
            let i = 3 * (row * w + x0 + col);
            data[i..i + 3].copy_from_slice(&rgb);
        };
        for row in 0..side {
            for col in 0..side {
                put(col, row, [40, 40, 46]);
            }
        }
        let line = |a: [f32; 2], b: [f32; 2], rgb: [u8; 3], put: &mut dyn FnMut(usize, usize, [u8; 3])| {
            let n = (((b[0] - a[0]).hypot(b[1] - a[1])) * scale * 2.0).ceil().max(1.0) as usize;
            for k in 0..=n {
                let t = k as f32 / n as f32;
                if let Some((col, row)) = to_px(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])) {
                    put(col, row, rgb);
                }
            }
        };
        for i in 0..poly.len() {
            line(poly[i], poly[(i + 1) % poly.len()], [230, 230, 230], &mut put);
        }
        if let Some([a, b]) = s.segmentation.fold_segment {
            line(a, b, [80, 200, 80], &mut put);
        }
        // Points drawn lowest first, so the top layer shows.
        let mut order: Vec<usize> = (0..s.last.points.len()).filter(|&i| s.last.valid[i]).collect();
        order.sort_by(|&a, &b| s.last.points[a][2].total_cmp(&s.last.points[b][2]));
        let r = (0.003 * scale).round().max(1.0) as i64;
        for i in order {
            let p = s.last.points[i];
            let rgb = match s.last.labels[i] {
                1 => [220, 90, 60],
                0 => [60, 125, 210],
                _ => [170, 170, 170],
            };
            if let Some((col, row)) = to_px(p[0], p[1]) {
                for dr in -r..=r {
                    for dc in -r..=r {
                        let (cc, rr) = (col as i64 + dc, row as i64 + dr);
                        if cc >= 0 && rr >= 0 && (cc as usize) < side && (rr as usize) < side {
                            put(cc as usize, rr as usize, rgb);
                        }
                    }
                }
            }
        }
    }

    /// Number of cloth pixels per camera in the last render (diagnostics).
    pub fn cloth_pixels(&self) -> Vec<usize> {
        self.frames.iter().map(|f| f.surface.iter().filter(|s| **s == Surface::Cloth).count()).collect()
    }
}

fn valid_points(cloud: &PaddedCloud) -> impl Iterator<Item = ([f32; 3], i8)> + '_ {
    cloud.points.iter().zip(&cloud.labels).zip(&cloud.valid).filter(|(_, v)| **v).map(|((p, l), _)| (*p, *l))
}
