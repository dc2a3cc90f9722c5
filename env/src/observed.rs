//! The observed environment: the half-fold task seen through one observation mode (the
//! particles themselves, or the cameras' perception pipeline), acting in [-1, 1] action units
//! and reporting one typed [`StepResult`] per reset or step. The Python env and every
//! [`crate::Batch`] are made of these, so a Rust user gets exactly Python's observations.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::config::{ClothConfig, EnvConfig};
use crate::error::{Error, Result};
use crate::perception::{CameraObservation, ObsMode, Perceiver, PerceptionConfig, RgbImage};
use crate::task::{HalfFold, ResetOptions, StepOutcome};

/// `info["is_success"]`: the final IoU is at least this.
pub const SUCCESS_IOU: f32 = 0.8;

/// How an environment is observed (`obs_mode`).
#[derive(Clone, Debug, PartialEq)]
pub enum ObsSpec {
    /// `"particles"`: every particle's position and label.
    Particles,
    /// `"particles_flat"`: the same as one flat vector (see [`ParticleObs::flat`]).
    ParticlesFlat,
    /// `"camera"`, `"camera_nolabel"` or `"rgbd"`: through the cameras.
    Camera(CameraSpec),
}

/// The observation modes, by name.
pub const OBS_MODES: [&str; 5] = ["particles", "particles_flat", "camera", "camera_nolabel", "rgbd"];

impl ObsSpec {
    /// The spec of `obs_mode` with `perception` (camera modes only; None: the defaults).
    /// Errors name the argument or field (`obs_mode`, `perception.cameras`, ...).
    pub fn new(obs_mode: &str, perception: Option<PerceptionConfig>) -> Result<Self> {
        let spec = match obs_mode {
            "particles" => Self::Particles,
            "particles_flat" => Self::ParticlesFlat,
            name => match ObsMode::parse(name) {
                Ok(mode) => return Ok(Self::Camera(CameraSpec::new(mode, perception.unwrap_or_default())?)),
                Err(_) => return Err(Error::config("obs_mode", format!("must be one of {OBS_MODES:?}, got {name:?}"))),
            },
        };
        if perception.is_some() {
            return Err(Error::config(
                "perception",
                format!("is only used with a camera obs_mode (camera, camera_nolabel, rgbd), not with {obs_mode:?}"),
            ));
        }
        Ok(spec)
    }

    /// The mode's name (`"particles"`, ..., `"rgbd"`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Particles => "particles",
            Self::ParticlesFlat => "particles_flat",
            Self::Camera(c) => c.mode.name(),
        }
    }

    /// The perception config of a camera mode.
    pub fn perception(&self) -> Option<&PerceptionConfig> {
        match self {
            Self::Camera(c) => Some(&c.config),
            _ => None,
        }
    }
}

/// A camera observation mode and its validated perception config.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraSpec {
    /// Which camera observation.
    pub mode: ObsMode,
    /// The perception pipeline's settings.
    pub config: PerceptionConfig,
}

impl CameraSpec {
    /// Validates `config` for `mode`: `rgbd` stacks the images, so every camera needs one size.
    pub fn new(mode: ObsMode, config: PerceptionConfig) -> Result<Self> {
        config.validate()?;
        if mode == ObsMode::Rgbd {
            let first = config.cameras[0].intrinsics;
            if config.cameras.iter().any(|c| (c.intrinsics.width, c.intrinsics.height) != (first.width, first.height)) {
                return Err(Error::config(
                    "perception.cameras",
                    "obs_mode 'rgbd' stacks the images: every camera needs the same width and height",
                ));
            }
        }
        Ok(Self { mode, config })
    }
}

/// One observation of the particles.
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleObs {
    /// Particle positions, metres.
    pub points: Vec<[f32; 3]>,
    /// 1 for the upper (folded) half, 0 for the bottom half.
    pub labels: Vec<u8>,
    /// Gripper position, metres.
    pub gripper: [f32; 3],
    /// Place target, metres.
    pub place: [f32; 3],
    /// Actions taken this episode.
    pub step: usize,
}

impl ParticleObs {
    fn of(task: &HalfFold) -> Self {
        Self {
            points: task.positions().to_vec(),
            labels: task.labels().to_vec(),
            gripper: task.gripper(),
            place: task.place(),
            step: task.step_index(),
        }
    }

    /// The parts of the `particles_flat` vector of `particles` P, in order, with their lengths:
    /// points (3 P), labels (P), gripper (3), place (3), step (1).
    pub fn flat_layout(particles: usize) -> [(&'static str, usize); 5] {
        [("points", 3 * particles), ("labels", particles), ("gripper", 3), ("place", 3), ("step", 1)]
    }

    /// The `particles_flat` vector, `4 P + 7` long, laid out as [`Self::flat_layout`].
    pub fn flat(&self) -> Vec<f32> {
        let mut v = Vec::with_capacity(4 * self.labels.len() + 7);
        v.extend_from_slice(self.points.as_flattened());
        v.extend(self.labels.iter().map(|&l| f32::from(l)));
        v.extend_from_slice(&self.gripper);
        v.extend_from_slice(&self.place);
        v.push(self.step as f32);
        v
    }
}

/// One camera observation with the robot's own state.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraObs {
    /// The labelled cloud (and the images in `rgbd`).
    pub camera: Arc<CameraObservation>,
    /// Gripper position, metres.
    pub gripper: [f32; 3],
    /// Place target, metres.
    pub place: [f32; 3],
    /// Actions taken this episode.
    pub step: usize,
}

/// An observation in the env's mode.
#[derive(Clone, Debug, PartialEq)]
pub enum Observation {
    /// `particles` and `particles_flat` (the binding flattens the latter).
    Particles(ParticleObs),
    /// The camera modes.
    Camera(CameraObs),
}

/// What every reset and step reports besides the observation (Python's `info`).
#[derive(Clone, Debug, PartialEq)]
pub struct StepInfo {
    /// Fold IoU of the current state.
    pub iou: f32,
    /// Fold IoU right after the reset.
    pub initial_iou: f32,
    /// The final fold IoU, on the last step.
    pub final_iou: Option<f32>,
    /// Whether the gripper lies outside the flat cloth's convex hull (the paper's c2).
    pub hull_exit: bool,
    /// Gripper position, metres.
    pub gripper: [f32; 3],
    /// Place target, metres.
    pub place: [f32; 3],
    /// Actions taken this episode.
    pub step: usize,
    /// Largest structural stretch seen this episode.
    pub max_stretch: f32,
    /// Camera modes: the perceiver's IoU estimate from the observed cloud.
    pub estimated_iou: Option<f32>,
    /// Camera modes: points beyond `max_points` in the observation.
    pub points_dropped: Option<usize>,
    /// At reset: this episode's cloth parameters.
    pub cloth: Option<ClothConfig>,
}

impl StepInfo {
    /// Whether the episode ended with a final IoU of at least [`SUCCESS_IOU`].
    pub fn is_success(&self) -> bool {
        self.final_iou.is_some_and(|f| f >= SUCCESS_IOU)
    }

    /// `(IoU - IoU_0) / (1 - IoU_0)`: 0 at reset, 1 for a perfect fold.
    pub fn normalized_performance(&self) -> f64 {
        let (iou, iou0) = (f64::from(self.iou), f64::from(self.initial_iou));
        if iou0 < 1.0 {
            (iou - iou0) / (1.0 - iou0)
        } else {
            0.0
        }
    }
}

/// What [`ObservedEnv::rollout`] reports for the k steps it took.
#[derive(Clone, Debug, PartialEq)]
pub struct ActionsRollout {
    /// The reward of each step, (k,).
    pub rewards: Vec<f32>,
    /// The fold IoU after each step, (k,).
    pub ious: Vec<f32>,
    /// Whether the episode ended (on the last step taken).
    pub terminated: bool,
    /// The final fold IoU, when it ended.
    pub final_iou: Option<f32>,
}

/// One reset or step: Gymnasium's `(obs, reward, terminated, info)` (never truncated).
#[derive(Clone, Debug, PartialEq)]
pub struct StepResult {
    /// The observation after the call.
    pub obs: Observation,
    /// Change of fold IoU (0 at reset).
    pub reward: f32,
    /// Whether the episode ended.
    pub terminated: bool,
    /// The info values.
    pub info: StepInfo,
}

/// Finite bounds of everything an observation holds, for the observation space: every value
/// an env of this config emits lies within them.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SpaceBounds {
    /// Particles P.
    pub particles: usize,
    /// `task.max_steps` (the step counter runs from 0 to it).
    pub max_steps: usize,
    /// The gripper's box: the workspace, its floor raised to `task.min_gripper_z`.
    pub gripper: [[f32; 3]; 2],
    /// Any particle, cloud point or place: the workspace and every pose the config allows
    /// (translation within [-1, 1] m), grown by twice the cloth's diagonal.
    pub points: [[f32; 3]; 2],
    /// Camera modes: the cloud's size M (`max_points`).
    pub max_points: Option<usize>,
    /// `rgbd`: cameras, height and width of the images.
    pub images: Option<[usize; 3]>,
    /// `rgbd`: the largest depth any camera reports (metres).
    pub depth_max: Option<f32>,
}

impl SpaceBounds {
    fn of(config: &EnvConfig, spec: &ObsSpec, particles: usize) -> Self {
        let t = &config.task;
        let [wx, wy, wz] = t.workspace;
        let gripper = [[wx[0], wy[0], wz[0].max(t.min_gripper_z)], [wx[1], wy[1], wz[1]]];
        let [w, h] = config.cloth.extent();
        let margin = 2.0 * w.hypot(h);
        let ws = t.workspace.map(|[lo, hi]| [f64::from(lo), f64::from(hi)]);
        let low = [ws[0][0].min(-1.0) - margin, ws[1][0].min(-1.0) - margin, ws[2][0].min(0.0) - margin];
        let high = [ws[0][1].max(1.0) + margin, ws[1][1].max(1.0) + margin, ws[2][1] + margin];
        let points = [low.map(|x| x as f32), high.map(|x| x as f32)];
        let perception = spec.perception();
        let rgbd = matches!(spec, ObsSpec::Camera(c) if c.mode == ObsMode::Rgbd);
        let (images, depth_max) = match perception {
            Some(p) if rgbd => {
                let i = p.cameras[0].intrinsics;
                (
                    Some([p.cameras.len(), i.height as usize, i.width as usize]),
                    Some(depth_max(p, points[0].map(f64::from), points[1].map(f64::from))),
                )
            }
            _ => (None, None),
        };
        Self {
            particles,
            max_steps: t.max_steps,
            gripper,
            points,
            max_points: perception.map(|p| p.max_points),
            images,
            depth_max,
        }
    }
}

/// A finite upper bound of any depth a camera reports: the farthest corner, from any camera, of
/// the box holding the table and every point the bounds allow (depth is the camera-frame z, at
/// most the distance), rounded up to the centimetre.
fn depth_max(p: &PerceptionConfig, low: [f64; 3], high: [f64; 3]) -> f32 {
    let t = f64::from(p.render.table_half_extent);
    let lo = [low[0].min(-t), low[1].min(-t), low[2].min(0.0)];
    let hi = [high[0].max(t), high[1].max(t), high[2].max(0.0)];
    let mut far: f64 = 0.0;
    for cam in &p.cameras {
        for corner in 0..8 {
            let c = [0, 1, 2].map(|k| if corner >> k & 1 == 1 { hi[k] } else { lo[k] });
            let d2: f64 = (0..3).map(|k| (c[k] - f64::from(cam.eye[k])).powi(2)).sum();
            far = far.max(d2.sqrt());
        }
    }
    ((far * 100.0).ceil() / 100.0) as f32
}

/// The camera side of an env: the episode's perceiver and its last observation.
#[derive(Clone)]
struct Camera {
    mode: ObsMode,
    perceiver: Perceiver,
    /// Shared with the results that report it, so a step copies no image.
    last: Arc<CameraObservation>,
}

/// The task observed through one [`ObsSpec`], acting in [-1, 1] units (the gripper moves by
/// `action * v`, its norm capped at v).
///
/// ```
/// use halffold_env::{EnvConfig, ObsSpec, ObservedEnv, ResetOptions};
/// let mut env = ObservedEnv::new(EnvConfig::default(), ObsSpec::Particles).unwrap();
/// let first = env.reset(Some(0), &ResetOptions::default()).unwrap();
/// assert_eq!(first.reward, 0.0);
/// let next = env.step([0.0, -1.0, 0.5]).unwrap();
/// assert!(!next.terminated && next.info.step == 1);
/// ```
#[derive(Clone)]
pub struct ObservedEnv {
    task: HalfFold,
    spec: ObsSpec,
    camera: Option<Camera>,
    initial_iou: f32,
}

impl ObservedEnv {
    /// An env of `config` observed as `spec`, reset with seed 0 (see [`HalfFold::new`]).
    pub fn new(config: EnvConfig, spec: ObsSpec) -> Result<Self> {
        Self::observe(HalfFold::new(config)?, spec)
    }

    /// `task` (just reset) observed as `spec`.
    pub fn observe(task: HalfFold, spec: ObsSpec) -> Result<Self> {
        let camera = match &spec {
            ObsSpec::Camera(c) => {
                let mut perceiver = Perceiver::new(&task, c.config.clone(), perceiver_seed(&task))?;
                let last = Arc::new(perceiver.observe(&task, c.mode)?);
                Some(Camera { mode: c.mode, perceiver, last })
            }
            _ => None,
        };
        let initial_iou = task.last_iou();
        Ok(Self { task, spec, camera, initial_iou })
    }

    /// Starts an episode (see [`HalfFold::reset`]); in camera modes the perceiver is remade
    /// for it, its noise seeded from the reset.
    pub fn reset(&mut self, seed: Option<u64>, options: &ResetOptions) -> Result<StepResult> {
        self.task.reset(seed, options)?;
        self.initial_iou = self.task.last_iou();
        if let Some(c) = &mut self.camera {
            c.perceiver.reset(&self.task, perceiver_seed(&self.task))?;
            c.last = Arc::new(c.perceiver.observe(&self.task, c.mode)?);
        }
        let mut result = self.current(0.0);
        result.info.cloth = Some(self.task.episode_cloth().clone());
        Ok(result)
    }

    /// One action in [-1, 1] units; NaN or infinite components are an [`Error::InvalidAction`],
    /// an ended episode an [`Error::EpisodeOver`] (checked once, by [`HalfFold::step`]).
    pub fn step(&mut self, action: [f32; 3]) -> Result<StepResult> {
        let outcome = self.step_unobserved(action)?;
        self.observe_step(outcome)
    }

    /// [`Self::step`] of an action [`Self::check_action`] accepted (the batch checks them all first).
    pub(crate) fn step_checked(&mut self, action: [f32; 3]) -> Result<StepResult> {
        let outcome = self.task.step_checked(self.metres(action));
        self.observe_step(outcome)
    }

    fn observe_step(&mut self, outcome: StepOutcome) -> Result<StepResult> {
        if let Some(c) = &mut self.camera {
            c.last = Arc::new(c.perceiver.observe(&self.task, c.mode)?);
        }
        let mut result = self.current(outcome.reward);
        result.terminated = outcome.terminated;
        result.info.final_iou = outcome.final_iou;
        Ok(result)
    }

    /// One action in [-1, 1] units without observing it (no camera noise is drawn): for
    /// open-loop rollouts.
    pub fn step_unobserved(&mut self, action: [f32; 3]) -> Result<StepOutcome> {
        self.task.step(self.metres(action))
    }

    /// Runs `actions` ([-1, 1] units) without observing them, stopping when the episode ends:
    /// open-loop evaluation in one call. An error (a NaN action, an ended episode) stops the
    /// rollout at that action and is returned; the steps before it stay taken.
    pub fn rollout(&mut self, actions: &[[f32; 3]]) -> Result<ActionsRollout> {
        let mut out = ActionsRollout {
            rewards: Vec::with_capacity(actions.len()),
            ious: Vec::with_capacity(actions.len()),
            terminated: false,
            final_iou: None,
        };
        for &a in actions {
            let step = self.step_unobserved(a)?;
            out.rewards.push(step.reward);
            out.ious.push(step.iou);
            if step.terminated {
                out.terminated = true;
                out.final_iou = step.final_iou;
                break;
            }
        }
        Ok(out)
    }

    /// Whether `action` ([-1, 1] units) may be stepped now: finite, and the episode not over
    /// ([`HalfFold::check_action`]).
    pub fn check_action(&self, action: [f32; 3]) -> Result<()> {
        self.task.check_action(self.metres(action))
    }

    /// An action in [-1, 1] units as the task's displacement in metres (`action * v`; finite
    /// stays finite, as v <= 1 m).
    fn metres(&self, action: [f32; 3]) -> [f32; 3] {
        let v = self.task.config().task.action_norm;
        [action[0] * v, action[1] * v, action[2] * v]
    }

    /// The current observation and info, with `reward` (terminated: whether the episode is over).
    pub fn current(&self, reward: f32) -> StepResult {
        let t = &self.task;
        let (gripper, place, step) = (t.gripper(), t.place(), t.step_index());
        let (obs, estimated_iou, points_dropped) = match &self.camera {
            None => (Observation::Particles(ParticleObs::of(t)), None, None),
            Some(c) => {
                let obs = CameraObs { camera: c.last.clone(), gripper, place, step };
                (Observation::Camera(obs), Some(c.perceiver.estimated_iou()), Some(c.last.dropped))
            }
        };
        let info = StepInfo {
            iou: t.last_iou(),
            initial_iou: self.initial_iou,
            final_iou: None,
            hull_exit: t.hull_exit(),
            gripper,
            place,
            step,
            max_stretch: t.max_stretch(),
            estimated_iou,
            points_dropped,
            cloth: None,
        };
        StepResult { obs, reward, terminated: t.is_done(), info }
    }

    /// Bounds of the observations, for the observation space.
    pub fn bounds(&self) -> SpaceBounds {
        SpaceBounds::of(self.task.config(), &self.spec, self.task.positions().len())
    }

    /// The task (the true simulator state).
    pub fn task(&self) -> &HalfFold {
        &self.task
    }

    /// The observation spec.
    pub fn spec(&self) -> &ObsSpec {
        &self.spec
    }

    /// The episode's perceiver (camera modes).
    pub fn perceiver(&self) -> Option<&Perceiver> {
        self.camera.as_ref().map(|c| &c.perceiver)
    }

    /// The fold IoU right after the last reset.
    pub fn initial_iou(&self) -> f32 {
        self.initial_iou
    }

    /// The camera picture: every view side by side, then the labelled cloud from above
    /// (camera modes only).
    pub fn render_camera(&mut self) -> Result<RgbImage> {
        match &mut self.camera {
            Some(c) => c.perceiver.render_rgb(&self.task),
            None => {
                Err(Error::config("obs_mode", "render_camera needs a camera obs_mode (camera, camera_nolabel, rgbd)"))
            }
        }
    }

    /// The whole state as bytes: the episode, the initial IoU and the perceiver; [`Self::restore`]
    /// continues it bit-identically.
    pub fn snapshot(&self) -> Vec<u8> {
        let state = ObservedState {
            task: self.task.snapshot().to_bytes(),
            initial_iou: self.initial_iou,
            perceiver: self.camera.as_ref().map(|c| c.perceiver.to_bytes()),
        };
        bincode::serialize(&state).expect("states always serialise")
    }

    /// Restores bytes of [`Self::snapshot`] (same config and obs mode).
    pub fn restore(&mut self, bytes: &[u8]) -> Result<()> {
        let bad = |m: String| Error::InvalidSnapshot(m);
        let state: ObservedState = bincode::deserialize(bytes).map_err(|e| bad(e.to_string()))?;
        let perceiver = match (&self.camera, state.perceiver) {
            (Some(c), Some(p)) => {
                let p = Perceiver::from_bytes(&p).map_err(|e| bad(e.to_string()))?;
                if p.config() != c.perceiver.config() {
                    return Err(bad("the perception state was made with another perception config".into()));
                }
                if p.particle_labels().len() != self.task.positions().len() {
                    return Err(bad(format!(
                        "the perception state is for {} particles, this env has {}",
                        p.particle_labels().len(),
                        self.task.positions().len()
                    )));
                }
                Some(p)
            }
            (None, None) => None,
            (None, Some(_)) => return Err(bad("state was made by an env with a camera obs_mode".into())),
            (Some(_), None) => return Err(bad("state was made by an env with a particle obs_mode".into())),
        };
        self.task.restore(&crate::task::Snapshot::from_bytes(&state.task)?)?;
        self.initial_iou = state.initial_iou;
        if let (Some(c), Some(p)) = (&mut self.camera, perceiver) {
            // The images of the last observation are not part of the state; its cloud is.
            let cloud = p.last_cloud().clone();
            let points = cloud.valid.iter().filter(|&&v| v).count() + cloud.dropped;
            c.last = Arc::new(CameraObservation { dropped: cloud.dropped, points, cloud, images: None });
            c.perceiver = p;
        }
        Ok(())
    }
}

impl From<HalfFold> for ObservedEnv {
    /// `task` observed through its particles.
    fn from(task: HalfFold) -> Self {
        Self::observe(task, ObsSpec::Particles).expect("particle observation cannot fail")
    }
}

#[derive(Serialize, Deserialize)]
struct ObservedState {
    task: Vec<u8>,
    initial_iou: f32,
    perceiver: Option<Vec<u8>>,
}

/// The seed of an episode's depth and label noise, derived from the env's seed stream as the
/// reset left it: a function of the reset's seed (or of the stream it continued), so the same
/// seed gives the same camera observations, and independent of the simulator's own draws.
fn perceiver_seed(task: &HalfFold) -> u64 {
    let stream = serde_json::to_vec(&task.snapshot().seed_stream).expect("rng states serialise");
    // FNV-1a, then a splitmix64 finaliser, salted so that the value is not any of the env's.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325 ^ 0x7065_7263_6569_7665; // "perceive"
    for b in stream {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h = (h ^ (h >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    h = (h ^ (h >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    h ^ (h >> 31)
}
