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
