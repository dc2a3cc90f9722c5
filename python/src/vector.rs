//! `_core.Batch`: N environments stepped together across rayon's threads, with Gymnasium's
//! `NEXT_STEP` autoreset done here (an env that ended on the previous call is reset on this one
//! and reports its reset observation with reward 0 and terminated False).

use halffold_env::{Batch as CoreBatch, Error, HalfFold, Perceiver, ResetOptions};
use numpy::ndarray::Array1;
use numpy::{IntoPyArray, PyArray1, PyArray3, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::conv::{self, BatchObsData, CameraObsData, CameraSpec, PyBatchObs};
use crate::env::Env;
use crate::errors::{enter, enter_py, internal, to_pyerr, to_pyerr_in};
use rayon::prelude::*;

/// Per-env scalars of a batched call.
type PyScalars<'py> = (
    Bound<'py, PyArray1<f32>>,  // reward
    Bound<'py, PyArray1<bool>>, // terminated
    Bound<'py, PyArray1<f32>>,  // iou
    Bound<'py, PyArray1<f32>>,  // final_iou (NaN where the episode goes on)
    Bound<'py, PyArray1<bool>>, // hull_exit
    Bound<'py, PyArray1<bool>>, // reset on this call (autoreset)
);

/// What `Batch.reset` returns: the batch observation, then `iou` and `hull_exit` per env.
type PyReset<'py> = (Bound<'py, PyAny>, Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<bool>>);

/// A batch camera observation: the observation dict, then `estimated_iou (N,)` and
/// `points_dropped (N,)`.
type PyCameraBatch<'py> = (Bound<'py, PyDict>, Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<i64>>);

/// One env's step outcome: `(reward, terminated, iou, final_iou or NaN, hull_exit)`.
type Outcome = (f32, bool, f32, f32, bool);

/// N environments of one config, stepped in parallel; with a camera `obs_mode`, one
/// `Perceiver` per env.
#[pyclass(module = "halffold._core", name = "Batch")]
pub struct Batch {
    inner: CoreBatch,
    camera: Option<BatchCamera>,
}

/// The camera side of a batch: per env, the episode's perceiver and its last observation (what
/// a masked reset reports for the envs it leaves alone).
struct BatchCamera {
    spec: CameraSpec,
    perceivers: Vec<Perceiver>,
    last: Vec<CameraObsData>,
}

impl BatchCamera {
    fn to_py<'py>(&self, py: Python<'py>) -> PyResult<PyCameraBatch<'py>> {
        let obs = conv::batch_camera_obs_to_py(py, &self.last)?;
        let iou: Vec<f32> = self.last.iter().map(|d| d.estimated_iou).collect();
        let dropped: Vec<i64> = self.last.iter().map(|d| d.obs.dropped as i64).collect();
        Ok((obs, Array1::from_vec(iou).into_pyarray(py), Array1::from_vec(dropped).into_pyarray(py)))
    }
}

struct Scalars {
    reward: Vec<f32>,
    terminated: Vec<bool>,
    iou: Vec<f32>,
    final_iou: Vec<f32>,
    hull_exit: Vec<bool>,
    reset: Vec<bool>,
}

impl Scalars {
    fn into_py(self, py: Python<'_>) -> PyScalars<'_> {
        (
            Array1::from_vec(self.reward).into_pyarray(py),
            Array1::from_vec(self.terminated).into_pyarray(py),
            Array1::from_vec(self.iou).into_pyarray(py),
            Array1::from_vec(self.final_iou).into_pyarray(py),
            Array1::from_vec(self.hull_exit).into_pyarray(py),
            Array1::from_vec(self.reset).into_pyarray(py),
        )
    }
}

#[pymethods]
impl Batch {
    /// `n` environments of the config (JSON), each reset with seed 0; `obs_mode` and
    /// `perception_json` as for `Env`.
    #[new]
    #[pyo3(signature = (config_json, n, obs_mode=None, perception_json=None))]
    fn new(
        py: Python<'_>,
        config_json: &str,
        n: usize,
        obs_mode: Option<&str>,
        perception_json: Option<&str>,
    ) -> PyResult<Self> {
        if n == 0 {
            return Err(PyValueError::new_err("num_envs must be at least 1, got 0"));
        }
        let spec = CameraSpec::parse(obs_mode, perception_json).map_err(|e| to_pyerr(py, e))?;
        let env: HalfFold = Env::from_json(py, config_json)?;
        let inner = CoreBatch::new(env, n);
        let camera = match spec {
            None => None,
            Some(spec) => {
                let envs = inner.envs();
                let spec_ref = &spec;
                let made = enter(py, move || {
                    let mut perceivers = Vec::with_capacity(envs.len());
                    let mut last = Vec::with_capacity(envs.len());
                    for env in envs {
                        let mut p = spec_ref.perceiver(env)?;
                        last.push(CameraObsData::take(env, &mut p, spec_ref.mode)?);
                        perceivers.push(p);
                    }
                    Ok((perceivers, last))
                })?;
                Some(BatchCamera { spec, perceivers: made.0, last: made.1 })
            }
        };
        Ok(Self { inner, camera })
    }

    /// The camera observation mode, None for particles.
    #[getter]
    fn obs_mode(&self) -> Option<&'static str> {
        self.camera.as_ref().map(|c| c.spec.mode.name())
    }

    /// The validated perception config, as JSON; None for particles.
    #[getter]
    fn perception_json(&self) -> Option<String> {
        self.camera.as_ref().map(|c| c.spec.config_json())
    }

    /// Env i's camera picture (H, W, 3) u8, as `Env.render_camera`. Camera modes only.
    fn render_camera<'py>(&mut self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyArray3<u8>>> {
        self.env(i)?;
        let env = &self.inner.envs()[i];
        let camera = self
            .camera
            .as_mut()
            .ok_or_else(|| PyValueError::new_err("this Batch has no camera: make it with a camera obs_mode"))?;
        let perceiver = &mut camera.perceivers[i];
        let image = enter(py, || perceiver.render_rgb(env))?;
        Ok(conv::rgb_image_to_py(py, image))
    }

    /// Number of environments N.
    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.len()
    }

    /// Number of particles P per environment.
    #[getter]
    fn num_particles(&self) -> usize {
        self.inner.envs()[0].positions().len()
    }

    /// The validated config, as JSON.
    #[getter]
    fn config_json(&self) -> String {
        self.inner.envs()[0].config().to_json()
    }

    /// Resets the environments where `mask` is true (all when `mask` is None), env i with
    /// `seeds[i]` (None: its own seed stream continues). Returns the batch observation (every
    /// env's current one) and `(iou, hull_exit)`.
    #[pyo3(signature = (seeds, options_json=None, mask=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Vec<Option<u64>>,
        options_json: Option<&str>,
        mask: Option<Vec<bool>>,
    ) -> PyResult<PyReset<'py>> {
        let n = self.inner.len();
        if seeds.len() != n {
            return Err(PyValueError::new_err(format!("seed: expected {n} seeds, got {}", seeds.len())));
        }
        let mask = mask.unwrap_or_else(|| vec![true; n]);
        let camera_mode = self.camera.is_some();
        if mask.len() != n {
            return Err(PyValueError::new_err(format!("reset_mask: expected {n} entries, got {}", mask.len())));
        }
        let options: ResetOptions = conv::reset_options(py, options_json)?;
        let envs = self.inner.envs_mut();
        let camera = self.camera.as_mut();
        let (results, obs, iou, hull) = enter_py(py, move || {
            let results: Vec<halffold_env::Result<()>> = match camera {
                None => envs
                    .par_iter_mut()
                    .zip(seeds.par_iter())
                    .zip(mask.par_iter())
                    .map(|((env, seed), &m)| if m { env.reset(*seed, &options) } else { Ok(()) })
                    .collect(),
                Some(cam) => {
                    let mode = cam.spec.mode;
                    envs.par_iter_mut()
                        .zip(cam.perceivers.par_iter_mut())
                        .zip(cam.last.par_iter_mut())
                        .zip(seeds.par_iter())
                        .zip(mask.par_iter())
                        .map(|((((env, p), last), seed), &m)| {
                            if m {
                                env.reset(*seed, &options)?;
                                p.reset(env, conv::perceiver_seed(env))?;
                                *last = CameraObsData::take(env, p, mode)?;
                            }
                            Ok(())
                        })
                        .collect()
                }
            };
            let iou: Vec<f32> = envs.iter().map(|e| e.iou()).collect();
            let hull: Vec<bool> = envs.iter().map(|e| e.hull_exit()).collect();
            let obs = if camera_mode { None } else { Some(BatchObsData::of(envs)) };
            (results, obs, iou, hull)
        })?;
        for (i, r) in results.into_iter().enumerate() {
            r.map_err(|e| to_pyerr_in(py, e, Some(i)))?;
            if self.inner.envs()[i].is_done() {
                return Err(internal(py, format!("env {i} is done right after reset")));
            }
        }
        let obs = self.obs_to_py(py, obs)?;
        Ok((obs, Array1::from_vec(iou).into_pyarray(py), Array1::from_vec(hull).into_pyarray(py)))
    }

    /// Steps every environment with its action (float32 (N, 3) in [-1, 1] units; env i moves
    /// by `actions[i] * v`, norm capped at v). With `autoreset`, an env that ended on the previous
    /// call is reset instead (seed stream continued, no options) and reports its reset
    /// observation, reward 0 and terminated False (Gymnasium's NEXT_STEP). Without, stepping an
    /// ended env raises `EpisodeOverError`.
    #[pyo3(signature = (actions, autoreset=true))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f32>,
        autoreset: bool,
    ) -> PyResult<(Bound<'py, PyAny>, PyScalars<'py>)> {
        let n = self.inner.len();
        let shape = actions.shape();
        if shape != [n, 3] {
            return Err(PyValueError::new_err(format!("actions must have shape ({n}, 3), got {shape:?}")));
        }
        let flat = actions.as_slice().map_err(|_| internal(py, "actions must be contiguous".into()))?;
        let v = self.inner.envs()[0].config().task.action_norm;
        let scaled: Vec<[f32; 3]> = flat.chunks_exact(3).map(|a| conv::scale_action(a, v)).collect();
        // Check everything first, so that a bad action leaves the whole batch untouched.
        for (i, a) in scaled.iter().enumerate() {
            if !(autoreset && self.inner.envs()[i].is_done()) {
                if let Some(index) = a.iter().position(|x| !x.is_finite()) {
                    let value = flat[i * 3 + index];
                    return Err(to_pyerr_in(py, Error::InvalidAction { index, value }, Some(i)));
                }
                if self.inner.envs()[i].is_done() {
                    return Err(to_pyerr_in(py, Error::EpisodeOver, Some(i)));
                }
            }
        }
        let reset: Vec<bool> = self.inner.envs().iter().map(|e| autoreset && e.is_done()).collect();
        let envs = self.inner.envs_mut();
        let reset_flags = reset.clone();
        let camera = self.camera.as_mut();
        let camera_mode = camera.is_some();
        let (results, obs) = enter_py(py, move || {
            let one = |env: &mut HalfFold, a: &[f32; 3], r: bool| -> halffold_env::Result<Outcome> {
                if r {
                    env.reset(None, &ResetOptions::default())?;
                    Ok((0.0, false, env.iou(), f32::NAN, env.hull_exit()))
                } else {
                    let o = env.step(*a)?;
                    Ok((o.reward, o.terminated, o.iou, o.final_iou.unwrap_or(f32::NAN), o.hull_exit))
                }
            };
            let results: Vec<halffold_env::Result<Outcome>> = match camera {
                None => envs
                    .par_iter_mut()
                    .zip(scaled.par_iter())
                    .zip(reset_flags.par_iter())
                    .map(|((env, a), &r)| one(env, a, r))
                    .collect(),
                Some(cam) => {
                    let mode = cam.spec.mode;
                    envs.par_iter_mut()
                        .zip(cam.perceivers.par_iter_mut())
                        .zip(cam.last.par_iter_mut())
                        .zip(scaled.par_iter())
                        .zip(reset_flags.par_iter())
                        .map(|((((env, p), last), a), &r)| {
                            let out = one(env, a, r)?;
                            if r {
                                p.reset(env, conv::perceiver_seed(env))?;
                            }
                            *last = CameraObsData::take(env, p, mode)?;
                            Ok(out)
                        })
                        .collect()
                }
            };
            (results, if camera_mode { None } else { Some(BatchObsData::of(envs)) })
        })?;
        let mut s = Scalars {
            reward: Vec::with_capacity(n),
            terminated: Vec::with_capacity(n),
            iou: Vec::with_capacity(n),
            final_iou: Vec::with_capacity(n),
            hull_exit: Vec::with_capacity(n),
            reset,
        };
        for (i, r) in results.into_iter().enumerate() {
            let (reward, terminated, iou, final_iou, hull_exit) = r.map_err(|e| to_pyerr_in(py, e, Some(i)))?;
            s.reward.push(reward);
            s.terminated.push(terminated);
            s.iou.push(iou);
            s.final_iou.push(final_iou);
            s.hull_exit.push(hull_exit);
        }
        Ok((self.obs_to_py(py, obs)?, s.into_py(py)))
    }

    /// Env i's whole episode state as bytes.
    fn snapshot(&self, i: usize) -> PyResult<Vec<u8>> {
        self.env(i).map(|e| e.snapshot().to_bytes())
    }

    /// The cloth parameters of env i's episode, as JSON.
    fn episode_cloth_json(&self, i: usize) -> PyResult<String> {
        self.env(i).map(|e| serde_json::to_string(e.episode_cloth()).expect("cloth configs serialise"))
    }

    /// Whether env i will be reset by the next `step(autoreset=True)`.
    fn pending_reset(&self) -> Vec<bool> {
        self.inner.envs().iter().map(|e| e.is_done()).collect()
    }

    fn __repr__(&self) -> String {
        format!("Batch(num_envs={}, particles={})", self.inner.len(), self.num_particles())
    }
}

impl Batch {
    /// The batch observation: the particles' tuple, or in camera modes `(obs dict,
    /// estimated_iou, points_dropped)` from the perceivers' last observations.
    fn obs_to_py<'py>(&self, py: Python<'py>, particles: Option<BatchObsData>) -> PyResult<Bound<'py, PyAny>> {
        match (particles, self.camera.as_ref()) {
            (Some(obs), _) => {
                let t: PyBatchObs<'py> = conv::batch_obs_to_py(py, obs);
                Ok(t.into_pyobject(py)?.into_any())
            }
            (None, Some(cam)) => Ok(cam.to_py(py)?.into_pyobject(py)?.into_any()),
            (None, None) => Err(internal(py, "no observation gathered".into())),
        }
    }

    fn env(&self, i: usize) -> PyResult<&HalfFold> {
        self.inner
            .envs()
            .get(i)
            .ok_or_else(|| PyValueError::new_err(format!("env index {i} out of range (num_envs {})", self.inner.len())))
    }
}
