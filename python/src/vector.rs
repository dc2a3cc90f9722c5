//! `_core.Batch`: N observed environments stepped together across rayon's threads
//! (`halffold_env::Batch`, which owns the autoreset and the action checks). Each call returns
//! the batched observation and one `info` dict per env, built like the single env's.

use halffold_env::{render_particles, Batch as CoreBatch, BatchStep, EnvArgs, ObsSpec, ParticleView};
use numpy::ndarray::Array1;
use numpy::{IntoPyArray, PyReadonlyArrayDyn};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::conv;
use crate::env::{actions3, reset_options};
use crate::errors::{enter, BindResult};

/// N environments of one set of arguments (as `Env`), stepped in parallel.
#[pyclass(module = "halffold._core", name = "Batch")]
pub struct Batch {
    inner: CoreBatch,
}

#[pymethods]
impl Batch {
    /// `n` environments made from `args_json` (as for `Env`).
    #[new]
    #[pyo3(signature = (args_json, n))]
    fn new(py: Python<'_>, args_json: &str, n: usize) -> BindResult<Self> {
        let args = EnvArgs::from_json(args_json)?;
        let inner = enter(py, || CoreBatch::new(args.build()?, n))?;
        Ok(Self { inner })
    }

    /// The observation mode.
    #[getter]
    fn obs_mode(&self) -> &'static str {
        self.first().spec().name()
    }

    /// The full perception config in camera modes (None for particles).
    #[getter]
    fn perception<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.first().spec().perception().map(|p| conv::to_py(py, p)).transpose()
    }

    /// The full, validated config (a fresh dict).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        conv::to_py(py, self.first().task().config())
    }

    /// The bounds of one env's observation space.
    #[getter]
    fn bounds<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        conv::to_py(py, &self.first().bounds())
    }

    /// Number of environments N.
    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.len()
    }

    /// Number of particles P per environment.
    #[getter]
    fn num_particles(&self) -> usize {
        self.first().task().positions().len()
    }

    /// Resets the environments where `mask` is true (all when None), env i with `seeds[i]`.
    /// Returns `(obs, infos)`: the batch observation (every env's current one) and one info
    /// dict per env.
    #[pyo3(signature = (seeds, options_json=None, mask=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Vec<Option<u64>>,
        options_json: Option<&str>,
        mask: Option<Vec<bool>>,
    ) -> BindResult<Bound<'py, PyTuple>> {
        let options = reset_options(options_json)?;
        let batch = &mut self.inner;
        let results = enter(py, move || batch.reset_masked(&seeds, &options, mask.as_deref()))?;
        let infos = conv::infos_to_py(py, &results)?;
        let obs = conv::batch_obs_to_py(py, results, self.flat())?;
        Ok((obs, infos).into_pyobject(py)?)
    }

    /// Steps env i with `actions[i]` (float32 (N, 3), [-1, 1] units). With `autoreset`, an env
    /// that ended on the previous call is reset instead (Gymnasium's NEXT_STEP); without,
    /// stepping an ended env raises `EpisodeOverError`. Returns `(obs, rewards (N,),
    /// terminated (N,), infos, was_reset (N,))`.
    #[pyo3(signature = (actions, autoreset=true))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArrayDyn<'py, f32>,
        autoreset: bool,
    ) -> BindResult<Bound<'py, PyTuple>> {
        // Rows of 3 here; their count is the batch's own check.
        let actions = actions3(&actions, &format!("({}, 3)", self.inner.len()))?;
        let batch = &mut self.inner;
        let BatchStep { results, reset } = enter(py, move || batch.step(&actions, autoreset))?;
        let rewards: Vec<f32> = results.iter().map(|r| r.reward).collect();
        let terminated: Vec<bool> = results.iter().map(|r| r.terminated).collect();
        let infos = conv::infos_to_py(py, &results)?;
        let obs = conv::batch_obs_to_py(py, results, self.flat())?;
        let arrays = (
            Array1::from_vec(rewards).into_pyarray(py),
            Array1::from_vec(terminated).into_pyarray(py),
            infos,
            Array1::from_vec(reset).into_pyarray(py),
        );
        Ok((obs, arrays.0, arrays.1, arrays.2, arrays.3).into_pyobject(py)?)
    }

    /// Env i's camera picture (H, W, 3) u8, as `Env.render_camera`. Camera modes only.
    fn render_camera<'py>(&mut self, py: Python<'py>, i: usize) -> BindResult<Bound<'py, PyAny>> {
        let env = self.inner.env_mut(i)?;
        let image = enter(py, move || env.render_camera())?;
        Ok(conv::rgb_image_to_py(py, image))
    }

    /// Env i's picture in the particle modes, as `Env.render_particles`.
    #[pyo3(signature = (i, header=0))]
    fn render_particles<'py>(&self, py: Python<'py>, i: usize, header: u32) -> BindResult<Bound<'py, PyAny>> {
        let task = self.inner.env(i)?.task();
        let view = ParticleView { header, ..ParticleView::framing(task.config()) };
        Ok(conv::rgb_image_to_py(py, render_particles(task, &view)))
    }

    /// Env i's whole state as bytes (as `Env.snapshot`).
    fn snapshot(&self, i: usize) -> BindResult<Vec<u8>> {
        Ok(self.inner.env(i)?.snapshot())
    }

    /// Whether env i will be reset by the next `step(autoreset=True)`.
    fn pending_reset(&self) -> Vec<bool> {
        self.inner.envs().iter().map(|e| e.task().is_done()).collect()
    }

    fn __repr__(&self) -> String {
        format!(
            "Batch(num_envs={}, particles={}, obs_mode={})",
            self.inner.len(),
            self.num_particles(),
            self.obs_mode()
        )
    }
}

impl Batch {
    /// The native batch.
    pub(crate) fn inner(&self) -> &CoreBatch {
        &self.inner
    }

    fn first(&self) -> &halffold_env::ObservedEnv {
        &self.inner.envs()[0]
    }

    fn flat(&self) -> bool {
        matches!(self.first().spec(), ObsSpec::ParticlesFlat)
    }
}
