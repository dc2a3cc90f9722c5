//! `_core.Env`: one HalfFold environment. Python's `HalfFoldEnv` holds one and does the argument
//! handling; each `step` is one call here, with the GIL released during physics.

use halffold_env::{EnvConfig, Error, HalfFold, Perceiver, Snapshot};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyTuple, PyType};

use crate::conv::{self, CameraObsData, CameraSpec, ObsData};
use crate::errors::{enter, internal, to_pyerr};

/// What one `Env.step` returns: the observation `(points, labels, gripper, place, step)` then
/// `reward, terminated, iou, final_iou (None before the end), hull_exit`.
type PyStep<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<i8>>,
    Bound<'py, PyArray1<f32>>,
    Bound<'py, PyArray1<f32>>,
    i64,
    f32,
    bool,
    f32,
    Option<f32>,
    bool,
);

/// What `Env.step` returns in a camera mode: the observation dict, then `reward, terminated,
/// iou, final_iou, hull_exit, estimated_iou, points_dropped`.
type PyCameraStep<'py> = (Bound<'py, PyDict>, f32, bool, f32, Option<f32>, bool, f32, usize);

/// What `Env.rollout` returns: `(rewards, iou, terminated, final_iou)`.
type PyRollout<'py> = (Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<f32>>, bool, Option<f32>);

/// One HalfFold environment, made from a JSON config (see `EnvConfig`); with a camera
/// `obs_mode`, it also holds the episode's `Perceiver` (remade at each reset), and `reset` and
/// `step` return camera observations.
#[pyclass(module = "halffold._core", name = "Env")]
pub struct Env {
    inner: HalfFold,
    camera: Option<Camera>,
}

/// The camera side of an env: the settings and the perceiver of the current episode.
struct Camera {
    spec: CameraSpec,
    perceiver: Perceiver,
    /// Points that did not fit in the padded cloud, in the last observation.
    dropped: usize,
}

impl Env {
    pub fn from_json(py: Python<'_>, config_json: &str) -> PyResult<HalfFold> {
        let config = EnvConfig::from_json(config_json).map_err(|e| to_pyerr(py, e))?;
        enter(py, move || HalfFold::new(config))
    }

    fn camera_mut(&mut self) -> PyResult<(&HalfFold, &mut Camera)> {
        match self.camera.as_mut() {
            Some(c) => Ok((&self.inner, c)),
            None => Err(PyValueError::new_err("this Env has no camera: make it with a camera obs_mode")),
        }
    }
}

#[pymethods]
impl Env {
    /// `obs_mode`: None (particles) or `"camera"`, `"camera_nolabel"`, `"rgbd"`;
    /// `perception_json`: a `PerceptionConfig` as JSON (missing fields default; camera modes only).
    #[new]
    #[pyo3(signature = (config_json, obs_mode=None, perception_json=None))]
    fn new(py: Python<'_>, config_json: &str, obs_mode: Option<&str>, perception_json: Option<&str>) -> PyResult<Self> {
        let spec = CameraSpec::parse(obs_mode, perception_json).map_err(|e| to_pyerr(py, e))?;
        let inner = Self::from_json(py, config_json)?;
        let camera = match spec {
            None => None,
            Some(spec) => {
                let env = &inner;
                let perceiver = enter(py, || spec.perceiver(env))?;
                let dropped = perceiver.last_cloud().dropped;
                Some(Camera { spec, perceiver, dropped })
            }
        };
        Ok(Self { inner, camera })
    }

    /// The camera observation mode (`"camera"`, `"camera_nolabel"`, `"rgbd"`), None for particles.
    #[getter]
    fn obs_mode(&self) -> Option<&'static str> {
        self.camera.as_ref().map(|c| c.spec.mode.name())
    }

    /// The validated perception config, as JSON (every field filled in); None for particles.
    #[getter]
    fn perception_json(&self) -> Option<String> {
        self.camera.as_ref().map(|c| c.spec.config_json())
    }

    /// The perceiver's fold IoU estimate from the last observed cloud (labelled, or split by the
    /// fold line without labels); None for particles.
    #[getter]
    fn estimated_iou(&self) -> Option<f32> {
        self.camera.as_ref().map(|c| c.perceiver.estimated_iou())
    }

    /// Points of the last camera observation that did not fit in `max_points`; None for particles.
    #[getter]
    fn points_dropped(&self) -> Option<usize> {
        self.camera.as_ref().map(|c| c.dropped)
    }

    /// The validated config, as JSON (every field filled in).
    #[getter]
    fn config_json(&self) -> String {
        self.inner.config().to_json()
    }

    /// Number of particles P (fixed once made).
    #[getter]
    fn num_particles(&self) -> usize {
        self.inner.positions().len()
    }

    /// Largest gripper displacement per action in metres (`task.action_norm`, v).
    #[getter]
    fn action_norm(&self) -> f32 {
        self.inner.config().task.action_norm
    }

    /// The step limit (`task.max_steps`).
    #[getter]
    fn max_steps(&self) -> usize {
        self.inner.config().task.max_steps
    }

    /// Starts an episode: `seed=None` continues the env's own seed stream. `options_json`:
    /// `{"cloth": {elastic, bending, mass, damping, friction, table_friction}, "pose": {...}}`.
    /// Returns the observation: `(points, labels, gripper, place, step)` for particles, the
    /// observation dict in camera modes (the perceiver is remade for the episode, its noise
    /// seeded from the reset).
    #[pyo3(signature = (seed=None, options_json=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>, options_json: Option<&str>) -> PyResult<Bound<'py, PyAny>> {
        let options = conv::reset_options(py, options_json)?;
        let env = &mut self.inner;
        match self.camera.as_mut() {
            None => {
                let obs = enter(py, move || {
                    env.reset(seed, &options)?;
                    Ok(ObsData::of(env))
                })?;
                Ok(conv::obs_to_py(py, obs).into_pyobject(py)?.into_any())
            }
            Some(camera) => {
                let data = enter(py, || {
                    env.reset(seed, &options)?;
                    camera.perceiver.reset(env, conv::perceiver_seed(env))?;
                    CameraObsData::take(env, &mut camera.perceiver, camera.spec.mode)
                })?;
                camera.dropped = data.obs.dropped;
                Ok(conv::camera_obs_to_py(py, data)?.into_any())
            }
        }
    }

    /// One action in [-1, 1] units (float32, shape (3,)): the gripper moves by `action * v`,
    /// its norm capped at v. Returns `(points, labels, gripper, place, step, reward, terminated,
    /// iou, final_iou, hull_exit)` for particles; in camera modes `(obs dict, reward,
    /// terminated, iou, final_iou, hull_exit, estimated_iou, points_dropped)`.
    fn step<'py>(&mut self, py: Python<'py>, action: PyReadonlyArray1<'py, f32>) -> PyResult<Bound<'py, PyTuple>> {
        let a = action.as_slice().map_err(|_| internal(py, "action must be contiguous".into()))?;
        if a.len() != 3 {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "action must have shape (3,), got ({},)",
                a.len()
            )));
        }
        let action = conv::scale_action(a, self.inner.config().task.action_norm);
        let env = &mut self.inner;
        if let Some(camera) = self.camera.as_mut() {
            let (data, out) = enter(py, || {
                let out = env.step(action)?;
                Ok((CameraObsData::take(env, &mut camera.perceiver, camera.spec.mode)?, out))
            })?;
            camera.dropped = data.obs.dropped;
            let estimated = data.estimated_iou;
            let obs = conv::camera_obs_to_py(py, data)?;
            let t: PyCameraStep<'py> =
                (obs, out.reward, out.terminated, out.iou, out.final_iou, out.hull_exit, estimated, camera.dropped);
            return t.into_pyobject(py);
        }
        let (obs, out) = enter(py, move || {
            let out = env.step(action)?;
            Ok((ObsData::of(env), out))
        })?;
        let (points, labels, gripper, place, step) = conv::obs_to_py(py, obs);
        let t: PyStep<'py> =
            (points, labels, gripper, place, step, out.reward, out.terminated, out.iou, out.final_iou, out.hull_exit);
        t.into_pyobject(py)
    }

    /// The camera picture for `render_mode="rgb_array"` (H, W, 3) u8: every camera's view side
    /// by side, then a top-down panel of the last observed cloud (upper orange, bottom blue,
    /// unlabelled grey, the t = 0 polygon white, the fold line green). Camera modes only.
    fn render_camera<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let (env, camera) = self.camera_mut()?;
        let perceiver = &mut camera.perceiver;
        let image = enter(py, || perceiver.render_rgb(env))?;
        Ok(conv::rgb_image_to_py(py, image))
    }

    /// The perceiver's whole state as bytes (None for particles); `restore_perceiver` continues
    /// its observations identically.
    fn perceiver_snapshot<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyBytes>> {
        self.camera.as_ref().map(|c| PyBytes::new(py, &c.perceiver.to_bytes()))
    }

    /// Restores bytes from `perceiver_snapshot` (same perception config and cloth).
    fn restore_perceiver(&mut self, py: Python<'_>, state: &[u8]) -> PyResult<()> {
        let n = self.inner.positions().len();
        let (_, camera) = self.camera_mut()?;
        let snapshot_err = |m: String| to_pyerr(py, Error::InvalidSnapshot(m));
        let perceiver = Perceiver::from_bytes(state).map_err(|e| snapshot_err(e.to_string()))?;
        if perceiver.config() != &camera.spec.config {
            return Err(snapshot_err("the perception state was made with another perception config".into()));
        }
        if perceiver.particle_labels().len() != n {
            return Err(snapshot_err(format!(
                "the perception state is for {} particles, this env has {n}",
                perceiver.particle_labels().len()
            )));
        }
        camera.dropped = perceiver.last_cloud().dropped;
        camera.perceiver = perceiver;
        Ok(())
    }

    /// Runs actions (float32 (K, 3), [-1, 1] units) in one call, stopping when the episode ends.
    /// Returns `(rewards (k,), iou (k,), terminated, final_iou)` for the k <= K steps taken; the
    /// env is left where the last step left it. An error (NaN action, ended episode) stops the
    /// rollout at that step and raises.
    fn rollout<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<PyRollout<'py>> {
        if actions.shape()[1] != 3 {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "actions must have shape (K, 3), got {:?}",
                actions.shape()
            )));
        }
        let flat = actions.as_slice().map_err(|_| internal(py, "actions must be contiguous".into()))?;
        let v = self.inner.config().task.action_norm;
        let scaled: Vec<[f32; 3]> = flat.chunks_exact(3).map(|a| conv::scale_action(a, v)).collect();
        let env = &mut self.inner;
        let (rewards, ious, terminated, final_iou) = enter(py, move || {
            let (mut rewards, mut ious) = (Vec::with_capacity(scaled.len()), Vec::with_capacity(scaled.len()));
            for a in scaled {
                let out = env.step(a)?;
                rewards.push(out.reward);
                ious.push(out.iou);
                if out.terminated {
                    return Ok((rewards, ious, true, out.final_iou));
                }
            }
            Ok((rewards, ious, false, None))
        })?;
        Ok((rewards.into_pyarray(py), ious.into_pyarray(py), terminated, final_iou))
    }

    /// Particle positions (P, 3) in metres (a fresh array).
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        conv::obs_to_py(py, ObsData::of(&self.inner)).0
    }

    /// Per-particle labels (P,), 1 upper (folded half), 0 bottom.
    fn labels<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i8>> {
        conv::labels_i8(&self.inner).into_pyarray(py)
    }

    /// The frozen t = 0 bottom-half positions, the metric's reference (B, 3).
    fn bottom_reference<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let r = self.inner.bottom_reference();
        let a = numpy::ndarray::Array2::from_shape_vec((r.len(), 3), r.as_flattened().to_vec())
            .map_err(|e| internal(py, e.to_string()))?;
        Ok(a.into_pyarray(py))
    }

    /// Gripper position (metres).
    #[getter]
    fn gripper(&self) -> [f32; 3] {
        self.inner.gripper()
    }

    /// Place target (metres).
    #[getter]
    fn place(&self) -> [f32; 3] {
        self.inner.place()
    }

    /// Actions taken this episode.
    #[getter]
    fn step_index(&self) -> usize {
        self.inner.step_index()
    }

    /// Whether the episode has ended.
    #[getter]
    fn is_done(&self) -> bool {
        self.inner.is_done()
    }

    /// Fold IoU of the current state.
    #[getter]
    fn iou(&self) -> f32 {
        self.inner.iou()
    }

    /// The final fold IoU, once the episode has ended.
    #[getter]
    fn final_iou(&self) -> Option<f32> {
        self.inner.final_iou()
    }

    /// Whether the gripper lies outside the flat cloth's convex hull (the paper's c2).
    #[getter]
    fn hull_exit(&self) -> bool {
        self.inner.hull_exit()
    }

    /// Largest structural stretch seen this episode.
    #[getter]
    fn max_stretch(&self) -> f32 {
        self.inner.max_stretch()
    }

    /// The grasped particle's index.
    #[getter]
    fn pick_index(&self) -> usize {
        self.inner.pick_index()
    }

    /// Contact radius of a particle in metres.
    #[getter]
    fn particle_radius(&self) -> f32 {
        self.inner.particle_radius()
    }

    /// The cloth parameters of this episode (after randomisation and overrides), as JSON.
    #[getter]
    fn episode_cloth_json(&self) -> String {
        serde_json::to_string(self.inner.episode_cloth()).expect("cloth configs serialise")
    }

    /// Convex hull of the flat cloth at t = 0 (xy vertices).
    #[getter]
    fn hull(&self) -> Vec<[f32; 2]> {
        self.inner.hull().vertices.clone()
    }

    /// The whole episode state as bytes; `restore` continues it bit-identically.
    fn snapshot<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &self.inner.snapshot().to_bytes())
    }

    /// Restores bytes from `snapshot` (same config).
    fn restore(&mut self, py: Python<'_>, state: &[u8]) -> PyResult<()> {
        let snapshot = Snapshot::from_bytes(state).map_err(|e| to_pyerr(py, e))?;
        self.inner.restore(&snapshot).map_err(|e| to_pyerr(py, e))
    }

    /// Pickles as `(config, obs_mode, perception), (snapshot, perceiver snapshot or None)`.
    #[allow(clippy::type_complexity)]
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(
        Bound<'py, PyType>,
        (String, Option<&'static str>, Option<String>),
        (Bound<'py, PyBytes>, Option<Bound<'py, PyBytes>>),
    )> {
        let py = slf.py();
        let this = slf.borrow();
        let args = (this.config_json(), this.obs_mode(), this.perception_json());
        Ok((slf.get_type(), args, (this.snapshot(py), this.perceiver_snapshot(py))))
    }

    fn __setstate__(&mut self, py: Python<'_>, state: (Vec<u8>, Option<Vec<u8>>)) -> PyResult<()> {
        self.restore(py, &state.0)?;
        match (state.1, self.camera.is_some()) {
            (Some(p), true) => self.restore_perceiver(py, &p),
            (None, false) => Ok(()),
            _ => Err(to_pyerr(py, Error::InvalidSnapshot("the pickled perceiver does not match the obs_mode".into()))),
        }
    }

    fn __repr__(&self) -> String {
        let mode = self.obs_mode().map(|m| format!(", obs_mode={m}")).unwrap_or_default();
        format!(
            "Env(particles={}, step={}, done={}{mode})",
            self.num_particles(),
            self.inner.step_index(),
            self.inner.is_done()
        )
    }
}
