//! `_core.Env`: one observed HalfFold environment (`halffold_env::ObservedEnv`). Each `reset`
//! and `step` is one call returning Gymnasium's tuple, its `info` built here, with the GIL
//! released during physics.

use halffold_env::{
    render_particles, reset_options_from_json, EnvArgs, ObsSpec, ObservedEnv, ParticleView, ResetOptions,
};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArrayDyn};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyTuple, PyType};

use crate::conv;
use crate::errors::{enter, BindResult};

/// One HalfFold environment, made from its arguments as JSON (`{"preset", "config", "cloth",
/// "randomize", "max_steps", "obs_mode", "perception"}`, every key optional: see
/// `halffold_env::EnvArgs`). Actions are in [-1, 1] units.
#[pyclass(module = "halffold._core", name = "Env")]
pub struct Env {
    pub(crate) inner: ObservedEnv,
    args_json: String,
}

/// Parses reset options (`{"cloth": {...}, "pose": {...}}` as JSON); `None` is no options.
pub fn reset_options(json: Option<&str>) -> BindResult<ResetOptions> {
    Ok(json.map(reset_options_from_json).transpose()?.unwrap_or_default())
}

/// A shape as Python writes it: `(3,)`, `(2, 3)`, `()`.
fn shape_of(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!("({})", shape.iter().map(usize::to_string).collect::<Vec<_>>().join(", ")),
    }
}

/// A `(3,)` float32 action: the one check of its shape.
pub fn action3(action: &PyReadonlyArrayDyn<'_, f32>) -> BindResult<[f32; 3]> {
    let a = action.as_array();
    if a.shape() != [3] {
        let got = shape_of(a.shape());
        return Err(halffold_env::Error::ActionShape { what: "action", expected: "(3,)".into(), got }.into());
    }
    Ok([a[0], a[1], a[2]])
}

/// `(K, 3)` float32 actions, any K (`expected` names the shape in the error, e.g. `(K, 3)`): the
/// one check of their shape; a batch checks K itself.
pub fn actions3(actions: &PyReadonlyArrayDyn<'_, f32>, expected: &str) -> BindResult<Vec<[f32; 3]>> {
    let a = actions.as_array();
    match a.shape() {
        [_, 3] => Ok(a.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect()),
        shape => {
            let (expected, got) = (expected.to_string(), shape_of(shape));
            Err(halffold_env::Error::ActionShape { what: "actions", expected, got }.into())
        }
    }
}

#[pymethods]
impl Env {
    #[new]
    #[pyo3(signature = (args_json="{}"))]
    fn new(py: Python<'_>, args_json: &str) -> BindResult<Self> {
        let args = EnvArgs::from_json(args_json)?;
        let inner = enter(py, || args.build())?;
        Ok(Self { inner, args_json: args_json.to_string() })
    }

    /// The observation mode (`"particles"`, `"particles_flat"`, `"camera"`, ...).
    #[getter]
    fn obs_mode(&self) -> &'static str {
        self.inner.spec().name()
    }

    /// The full perception config in camera modes (None for particles).
    #[getter]
    fn perception<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.inner.spec().perception().map(|p| conv::to_py(py, p)).transpose()
    }

    /// The full, validated config (a fresh dict).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        conv::to_py(py, self.inner.task().config())
    }

    /// The validated config, as JSON (every field filled in).
    #[getter]
    fn config_json(&self) -> String {
        self.inner.task().config().to_json()
    }

    /// The bounds of the observation space (a dict, see `halffold_env::SpaceBounds`).
    #[getter]
    fn bounds<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        conv::to_py(py, &self.inner.bounds())
    }

    /// Number of particles P (fixed once made).
    #[getter]
    fn num_particles(&self) -> usize {
        self.inner.task().positions().len()
    }

    /// Largest gripper displacement per action in metres (`task.action_norm`, v).
    #[getter]
    fn action_norm(&self) -> f32 {
        self.inner.task().config().task.action_norm
    }

    /// The step limit (`task.max_steps`).
    #[getter]
    fn max_steps(&self) -> usize {
        self.inner.task().config().task.max_steps
    }

    /// Starts an episode: `seed=None` continues the env's seed stream (or, before any seed was
    /// given, draws one from entropy). `options_json`: `{"cloth": {...}, "pose": {...}}`.
    /// Returns `(obs, info)`.
    #[pyo3(signature = (seed=None, options_json=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        options_json: Option<&str>,
    ) -> BindResult<Bound<'py, PyTuple>> {
        let options = reset_options(options_json)?;
        let env = &mut self.inner;
        let r = enter(py, move || env.reset(seed, &options))?;
        let info = conv::info_to_py(py, &r.info)?;
        let obs = conv::obs_to_py(py, r.obs, self.flat())?;
        Ok((obs, info).into_pyobject(py)?)
    }

    /// One action in [-1, 1] units (float32, shape (3,)): the gripper moves by `action * v`,
    /// its norm capped at v. Returns `(obs, reward, terminated, truncated, info)`.
    fn step<'py>(&mut self, py: Python<'py>, action: PyReadonlyArrayDyn<'py, f32>) -> BindResult<Bound<'py, PyAny>> {
        let action = action3(&action)?;
        let env = &mut self.inner;
        let r = enter(py, move || env.step(action))?;
        Ok(conv::step_to_py(py, r, self.flat())?)
    }

    /// Runs actions (float32 (K, 3), [-1, 1] units) in one call, stopping when the episode ends,
    /// without observing them (`ObservedEnv::rollout`). Returns `(rewards (k,), iou (k,),
    /// terminated, final_iou)` for the k <= K steps taken. An error (NaN action, ended episode)
    /// stops the rollout there and raises.
    #[allow(clippy::type_complexity)]
    fn rollout<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArrayDyn<'py, f32>,
    ) -> BindResult<(Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<f32>>, bool, Option<f32>)> {
        let actions = actions3(&actions, "(K, 3)")?;
        let env = &mut self.inner;
        let r = enter(py, move || env.rollout(&actions))?;
        Ok((r.rewards.into_pyarray(py), r.ious.into_pyarray(py), r.terminated, r.final_iou))
    }

    /// The camera picture (H, W, 3) u8: every camera's view side by side, then a top-down
    /// panel of the last observed cloud. Camera modes only.
    fn render_camera<'py>(&mut self, py: Python<'py>) -> BindResult<Bound<'py, PyAny>> {
        let env = &mut self.inner;
        let image = enter(py, move || env.render_camera())?;
        Ok(conv::rgb_image_to_py(py, image))
    }

    /// The particle modes' picture (H, W, 3) u8: top view beside side view, `header` blank rows
    /// on top (for a caption).
    #[pyo3(signature = (header=0))]
    fn render_particles<'py>(&self, py: Python<'py>, header: u32) -> Bound<'py, PyAny> {
        let task = self.inner.task();
        let view = ParticleView { header, ..ParticleView::framing(task.config()) };
        conv::rgb_image_to_py(py, render_particles(task, &view))
    }

    /// Particle positions (P, 3) in metres (a fresh array).
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        rows(py, self.inner.task().positions())
    }

    /// Particle labels (P,) int8: 1 upper half, 0 bottom half.
    fn labels<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i8>> {
        self.inner.task().labels().iter().map(|&l| l as i8).collect::<Vec<_>>().into_pyarray(py)
    }

    /// The bottom half's positions frozen at t = 0 (B, 3): the metric's reference.
    fn bottom_reference<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        rows(py, self.inner.task().bottom_reference())
    }

    /// Gripper position (metres).
    #[getter]
    fn gripper(&self) -> [f32; 3] {
        self.inner.task().gripper()
    }

    /// Place target (metres).
    #[getter]
    fn place(&self) -> [f32; 3] {
        self.inner.task().place()
    }

    /// Actions taken this episode.
    #[getter]
    fn step_index(&self) -> usize {
        self.inner.task().step_index()
    }

    /// Whether the episode has ended.
    #[getter]
    fn is_done(&self) -> bool {
        self.inner.task().is_done()
    }

    /// Fold IoU of the current state.
    #[getter]
    fn iou(&self) -> f32 {
        self.inner.task().iou()
    }

    /// The final fold IoU, once the episode ended.
    #[getter]
    fn final_iou(&self) -> Option<f32> {
        self.inner.task().final_iou()
    }

    /// Index of the grasped particle.
    #[getter]
    fn pick_index(&self) -> usize {
        self.inner.task().pick_index()
    }

    /// Contact radius of a particle (metres).
    #[getter]
    fn particle_radius(&self) -> f32 {
        self.inner.task().particle_radius()
    }

    /// Convex hull of the flat cloth at t = 0 (xy vertices).
    #[getter]
    fn hull(&self) -> Vec<[f32; 2]> {
        self.inner.task().hull().vertices.clone()
    }

    /// The whole state as bytes (the episode, its initial IoU, the perceiver); `restore`
    /// continues it bit-identically.
    fn snapshot<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &self.inner.snapshot())
    }

    /// Restores bytes from `snapshot` (an env of the same arguments).
    fn restore(&mut self, state: &[u8]) -> BindResult<()> {
        Ok(self.inner.restore(state)?)
    }

    /// Pickles as the arguments and the state.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> (Bound<'py, PyType>, (String,), Bound<'py, PyBytes>) {
        let this = slf.borrow();
        (slf.get_type(), (this.args_json.clone(),), this.snapshot(slf.py()))
    }

    fn __setstate__(&mut self, state: Vec<u8>) -> BindResult<()> {
        self.restore(&state)
    }

    fn __repr__(&self) -> String {
        let t = self.inner.task();
        format!(
            "Env(particles={}, step={}, done={}, obs_mode={})",
            t.positions().len(),
            t.step_index(),
            t.is_done(),
            self.obs_mode()
        )
    }
}

impl Env {
    fn flat(&self) -> bool {
        matches!(self.inner.spec(), ObsSpec::ParticlesFlat)
    }
}

/// `(n, 3)` rows as a fresh array.
pub fn rows<'py>(py: Python<'py>, v: &[[f32; 3]]) -> Bound<'py, PyArray2<f32>> {
    numpy::ndarray::Array2::from_shape_vec((v.len(), 3), v.as_flattened().to_vec()).expect("n x 3").into_pyarray(py)
}
