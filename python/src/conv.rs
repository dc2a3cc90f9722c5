//! Every conversion between simulator data and numpy arrays. Arrays handed to Python are fresh
//! (they own their buffer, built from a `Vec` without a copy): the caller may keep them.

use halffold_env::{HalfFold, ResetOptions};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::prelude::*;

use crate::errors::to_pyerr;

/// One environment's observation, gathered with the GIL released.
pub struct ObsData {
    pub points: Vec<f32>,
    pub labels: Vec<i8>,
    pub gripper: [f32; 3],
    pub place: [f32; 3],
    pub step: i64,
}

impl ObsData {
    pub fn of(env: &HalfFold) -> Self {
        Self {
            points: env.positions().as_flattened().to_vec(),
            labels: labels_i8(env),
            gripper: env.gripper(),
            place: env.place(),
            step: env.step_index() as i64,
        }
    }
}

/// Python's view of one observation: `(points (P, 3) f32, labels (P,) i8, gripper (3,) f32,
/// place (3,) f32, step int)`.
pub type PyObs<'py> =
    (Bound<'py, PyArray2<f32>>, Bound<'py, PyArray1<i8>>, Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<f32>>, i64);

pub fn obs_to_py(py: Python<'_>, obs: ObsData) -> PyObs<'_> {
    let n = obs.labels.len();
    let points = Array2::from_shape_vec((n, 3), obs.points).expect("positions are n x 3").into_pyarray(py);
    (points, obs.labels.into_pyarray(py), vec3(py, obs.gripper), vec3(py, obs.place), obs.step)
}

pub fn vec3(py: Python<'_>, v: [f32; 3]) -> Bound<'_, PyArray1<f32>> {
    v.to_vec().into_pyarray(py)
}

pub fn labels_i8(env: &HalfFold) -> Vec<i8> {
    env.labels().iter().map(|&l| l as i8).collect()
}

/// A batch of observations, `[N, ...]`.
pub struct BatchObsData {
    pub n: usize,
    pub p: usize,
    pub points: Vec<f32>,
    pub labels: Vec<i8>,
    pub gripper: Vec<f32>,
    pub place: Vec<f32>,
    pub step: Vec<i64>,
}

impl BatchObsData {
    pub fn of(envs: &[HalfFold]) -> Self {
        let n = envs.len();
        let p = envs.first().map_or(0, |e| e.positions().len());
        let mut out = Self {
            n,
            p,
            points: Vec::with_capacity(n * p * 3),
            labels: Vec::with_capacity(n * p),
            gripper: Vec::with_capacity(n * 3),
            place: Vec::with_capacity(n * 3),
            step: Vec::with_capacity(n),
        };
        for env in envs {
            out.points.extend_from_slice(env.positions().as_flattened());
            out.labels.extend(env.labels().iter().map(|&l| l as i8));
            out.gripper.extend_from_slice(&env.gripper());
            out.place.extend_from_slice(&env.place());
            out.step.push(env.step_index() as i64);
        }
        out
    }
}

/// Python's view of a batch of observations: `(points (N, P, 3), labels (N, P), gripper (N, 3),
/// place (N, 3), step (N,) i64)`.
pub type PyBatchObs<'py> = (
    Bound<'py, PyArray3<f32>>,
    Bound<'py, PyArray2<i8>>,
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<i64>>,
);

pub fn batch_obs_to_py(py: Python<'_>, b: BatchObsData) -> PyBatchObs<'_> {
    let (n, p) = (b.n, b.p);
    (
        Array3::from_shape_vec((n, p, 3), b.points).expect("n x p x 3").into_pyarray(py),
        Array2::from_shape_vec((n, p), b.labels).expect("n x p").into_pyarray(py),
        Array2::from_shape_vec((n, 3), b.gripper).expect("n x 3").into_pyarray(py),
        Array2::from_shape_vec((n, 3), b.place).expect("n x 3").into_pyarray(py),
        Array1::from_vec(b.step).into_pyarray(py),
    )
}

/// Parses reset options (`{"cloth": {...}, "pose": {...}}` as JSON); `None` is no options.
pub fn reset_options(py: Python<'_>, json: Option<&str>) -> PyResult<ResetOptions> {
    match json {
        None => Ok(ResetOptions::default()),
        Some(json) => serde_json::from_str(json).map_err(|e| {
            to_pyerr(py, halffold_env::Error::Parse { what: "reset options", message: e.to_string() })
        }),
    }
}

/// An action scaled from [-1, 1] units to metres (`a * v`); the simulator caps its norm at `v`.
pub fn scale_action(action: &[f32], action_norm: f32) -> [f32; 3] {
    [action[0] * action_norm, action[1] * action_norm, action[2] * action_norm]
}

// -- camera observations ---------------------------------------------------------------------

use halffold_env::{CameraObservation, ObsMode, PerceptionConfig, Perceiver};
use numpy::ndarray::{Array4, Array5};
use pyo3::types::PyDict;

/// The camera settings of an env: the observation mode and the validated perception config.
#[derive(Clone, Debug)]
pub struct CameraSpec {
    pub mode: ObsMode,
    pub config: PerceptionConfig,
}

impl CameraSpec {
    /// Parses `obs_mode` (None: particles, no camera) and `perception_json` (None: defaults).
    /// Errors name the argument or the field (`obs_mode`, `perception.voxel_size`, ...).
    pub fn parse(obs_mode: Option<&str>, perception_json: Option<&str>) -> halffold_env::Result<Option<Self>> {
        let Some(name) = obs_mode else {
            if perception_json.is_some() {
                return Err(halffold_env::Error::config("perception", "is only used with a camera obs_mode"));
            }
            return Ok(None);
        };
        let mode = ObsMode::parse(name)?;
        let config = match perception_json {
            None => PerceptionConfig::default(),
            Some(json) => PerceptionConfig::from_json(json)?,
        };
        if mode == ObsMode::Rgbd {
            let first = config.cameras[0].intrinsics;
            if config.cameras.iter().any(|c| (c.intrinsics.width, c.intrinsics.height) != (first.width, first.height)) {
                return Err(halffold_env::Error::config(
                    "perception.cameras",
                    "obs_mode 'rgbd' stacks the images: every camera needs the same width and height",
                ));
            }
        }
        Ok(Some(Self { mode, config }))
    }

    /// The validated perception config as JSON (every field filled in).
    pub fn config_json(&self) -> String {
        serde_json::to_string(&self.config).expect("perception configs serialise")
    }

    /// The perceiver of the env's current episode (just reset).
    pub fn perceiver(&self, env: &HalfFold) -> halffold_env::Result<Perceiver> {
        Perceiver::new(env, self.config.clone(), perceiver_seed(env))
    }
}

/// The seed of an episode's depth and label noise, derived from the env's seed stream as the
/// reset left it: a function of the reset's seed (or of the stream it continued), so the same
/// seed gives the same camera observations, and independent of the simulator's own draws.
pub fn perceiver_seed(env: &HalfFold) -> u64 {
    let stream = serde_json::to_vec(&env.snapshot().seed_stream).expect("rng states serialise");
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

/// One camera observation gathered with the GIL released, plus the perceiver's IoU estimate.
pub struct CameraObsData {
    pub mode: ObsMode,
    pub obs: CameraObservation,
    pub gripper: [f32; 3],
    pub place: [f32; 3],
    pub step: i64,
    pub estimated_iou: f32,
}

impl CameraObsData {
    /// Observes `env` through `perceiver` (draws the perceiver's noise).
    pub fn take(env: &HalfFold, perceiver: &mut Perceiver, mode: ObsMode) -> halffold_env::Result<Self> {
        let obs = perceiver.observe(env, mode)?;
        Ok(Self {
            mode,
            obs,
            gripper: env.gripper(),
            place: env.place(),
            step: env.step_index() as i64,
            estimated_iou: perceiver.estimated_iou(),
        })
    }
}

/// A camera observation as the env's observation dict: `points (M, 3) f32, labels (M,) i8,
/// valid (M,) i8, gripper, place, step` in the cloud modes; `depth (C, H, W) f32, rgb
/// (C, H, W, 3) u8, gripper, place, step` in rgbd.
pub fn camera_obs_to_py(py: Python<'_>, data: CameraObsData) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    let CameraObsData { mode, obs, gripper, place, step, .. } = data;
    if mode == ObsMode::Rgbd {
        let images = obs.images.unwrap_or_default();
        let c = images.len();
        let (h, w) = images.first().map_or((0, 0), |im| (im.height as usize, im.width as usize));
        let mut depth = Vec::with_capacity(c * h * w);
        let mut rgb = Vec::with_capacity(c * h * w * 3);
        for im in images {
            depth.extend_from_slice(&im.depth);
            rgb.extend_from_slice(&im.rgb);
        }
        d.set_item("depth", Array3::from_shape_vec((c, h, w), depth).expect("c x h x w").into_pyarray(py))?;
        d.set_item("rgb", Array4::from_shape_vec((c, h, w, 3), rgb).expect("c x h x w x 3").into_pyarray(py))?;
    } else {
        let cloud = obs.cloud;
        let m = cloud.labels.len();
        let points = Array2::from_shape_vec((m, 3), cloud.points.as_flattened().to_vec()).expect("m x 3");
        d.set_item("points", points.into_pyarray(py))?;
        d.set_item("labels", cloud.labels.into_pyarray(py))?;
        let valid: Vec<i8> = cloud.valid.iter().map(|&v| i8::from(v)).collect();
        d.set_item("valid", valid.into_pyarray(py))?;
    }
    d.set_item("gripper", vec3(py, gripper))?;
    d.set_item("place", vec3(py, place))?;
    d.set_item("step", step)?;
    Ok(d)
}

/// A batch of camera observations (every env of one mode and config).
pub fn batch_camera_obs_to_py<'py>(py: Python<'py>, batch: &[CameraObsData]) -> PyResult<Bound<'py, PyDict>> {
    let n = batch.len();
    let mode = batch.first().map_or(ObsMode::Camera, |b| b.mode);
    let d = PyDict::new(py);
    let mut gripper = Vec::with_capacity(n * 3);
    let mut place = Vec::with_capacity(n * 3);
    let mut step = Vec::with_capacity(n);
    if mode == ObsMode::Rgbd {
        let first = batch.first().and_then(|b| b.obs.images.as_ref().and_then(|ims| ims.first()));
        let (h, w) = first.map_or((0, 0), |im| (im.height as usize, im.width as usize));
        let c = batch.first().and_then(|b| b.obs.images.as_ref()).map_or(0, |ims| ims.len());
        let mut depth = Vec::with_capacity(n * c * h * w);
        let mut rgb = Vec::with_capacity(n * c * h * w * 3);
        for b in batch {
            for im in b.obs.images.iter().flatten() {
                depth.extend_from_slice(&im.depth);
                rgb.extend_from_slice(&im.rgb);
            }
            gripper.extend_from_slice(&b.gripper);
            place.extend_from_slice(&b.place);
            step.push(b.step);
        }
        d.set_item("depth", Array4::from_shape_vec((n, c, h, w), depth).expect("n x c x h x w").into_pyarray(py))?;
        d.set_item("rgb", Array5::from_shape_vec((n, c, h, w, 3), rgb).expect("n x c x h x w x 3").into_pyarray(py))?;
    } else {
        let m = batch.first().map_or(0, |b| b.obs.cloud.labels.len());
        let mut points = Vec::with_capacity(n * m * 3);
        let mut labels = Vec::with_capacity(n * m);
        let mut valid = Vec::with_capacity(n * m);
        for b in batch {
            points.extend_from_slice(b.obs.cloud.points.as_flattened());
            labels.extend_from_slice(&b.obs.cloud.labels);
            valid.extend(b.obs.cloud.valid.iter().map(|&v| i8::from(v)));
            gripper.extend_from_slice(&b.gripper);
            place.extend_from_slice(&b.place);
            step.push(b.step);
        }
        d.set_item("points", Array3::from_shape_vec((n, m, 3), points).expect("n x m x 3").into_pyarray(py))?;
        d.set_item("labels", Array2::from_shape_vec((n, m), labels).expect("n x m").into_pyarray(py))?;
        d.set_item("valid", Array2::from_shape_vec((n, m), valid).expect("n x m").into_pyarray(py))?;
    }
    d.set_item("gripper", Array2::from_shape_vec((n, 3), gripper).expect("n x 3").into_pyarray(py))?;
    d.set_item("place", Array2::from_shape_vec((n, 3), place).expect("n x 3").into_pyarray(py))?;
    d.set_item("step", Array1::from_vec(step).into_pyarray(py))?;
    Ok(d)
}

/// An RGB image `(H, W, 3)` u8 of [`Perceiver::render_rgb`].
pub fn rgb_image_to_py(py: Python<'_>, image: halffold_env::RgbImage) -> Bound<'_, PyArray3<u8>> {
    let (h, w) = (image.height as usize, image.width as usize);
    Array3::from_shape_vec((h, w, 3), image.data).expect("h x w x 3").into_pyarray(py)
}
