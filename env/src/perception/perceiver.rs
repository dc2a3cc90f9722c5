//! The [`Perceiver`]: the t = 0 segmentation, the tracker, one observation per step and the
//! IoU estimate (see the [module docs](super)).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::config::{camera_error, ObsMode, PerceptionConfig};
use crate::camera::{
    add_depth_noise, estimate_fold_iou, ClothScene, CloudPoint, FoldLine, Frame, InitialSegmentation, LabelNoiseModel,
    PaddedCloud, Surface, UNLABELLED,
};
use crate::error::{Error, Result};
use crate::task::HalfFold;

/// The stream of the perceiver's generator that noises the depth images' non-cloth pixels (the
/// cloud and label noise draw from stream 0).
const IMAGE_NOISE_STREAM: u64 = 1;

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

/// Camera observations of one episode, the paper's pipeline (SPEC §3): made at reset, it fits
/// the t = 0 segmentation from its cameras' cloud, then tracks particle labels (ideally, or
/// with [`LabelNoise`](crate::LabelNoise)) and gives one [`CameraObservation`] per
/// [`observe`](Perceiver::observe) and an IoU estimate. All its randomness comes from one seeded
/// stream, and its state travels with snapshots.
#[derive(Debug, Serialize, Deserialize)]
#[serde(try_from = "PerceiverState", into = "PerceiverState")]
pub struct Perceiver {
    pub(super) state: PerceiverState,
    noise: Option<LabelNoiseModel>,
    pub(super) frames: Vec<Frame>,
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

pub(super) fn scene(env: &HalfFold) -> ClothScene<'_> {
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

    /// Number of cloth pixels per camera in the last render (diagnostics).
    pub fn cloth_pixels(&self) -> Vec<usize> {
        self.frames.iter().map(|f| f.surface.iter().filter(|s| **s == Surface::Cloth).count()).collect()
    }
}

fn valid_points(cloud: &PaddedCloud) -> impl Iterator<Item = ([f32; 3], i8)> + '_ {
    cloud.points.iter().zip(&cloud.labels).zip(&cloud.valid).filter(|(_, v)| **v).map(|((p, l), _)| (*p, *l))
}
