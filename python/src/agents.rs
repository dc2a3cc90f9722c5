//! Planning agents exposed to Python: the MPPI planner's ask/tell, the paper's batched cost,
//! and the Rust policies (Triangular, Random, fixed shapes, AdaFold-Oracle) over an `Env`.
//!
//! Rust policies read the true state through a private mirror of the caller's `Env`, synced from
//! its snapshot before each call (a copy of the episode state, tens of kilobytes), so these
//! bindings need nothing from `Env` beyond its Python methods. Actions cross in metres; the
//! Python wrappers in `halffold.agents` convert them to the env's [-1, 1] action units.

use halffold_agents::{batch_cost, CostConfig, CostInputs, Mppi, MppiConfig, OracleAgent};
use halffold_baselines::{Bounds, FixedShape, FoldGeometry, Policy, RandomPolicy, Shape, Split};
use halffold_env::{ConvexHull, EnvConfig, HalfFold, Snapshot};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray4, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use crate::errors::{enter_py, to_pyerr};

/// Adds the agents' classes to `halffold._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMppi>()?;
    m.add_class::<PyAgent>()?;
    m.add_function(wrap_pyfunction!(mppi_batch_cost, m)?)?;
    m.add_function(wrap_pyfunction!(mppi_weights, m)?)?;
    m.add_function(wrap_pyfunction!(fixed_path, m)?)?;
    m.add_function(wrap_pyfunction!(reference_grid_json, m)?)?;
    m.add("MPPI_DEFAULT_CONFIG", serde_json::to_string(&MppiConfig::default()).expect("configs serialise"))?;
    Ok(())
}

fn agents_err(e: halffold_agents::Error) -> PyErr {
    match e {
        halffold_agents::Error::Env(e) => Python::attach(|py| to_pyerr(py, e)),
        halffold_agents::Error::Protocol(m) => PyRuntimeError::new_err(m.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}

fn parse_mppi(json: Option<&str>) -> PyResult<MppiConfig> {
    let config: MppiConfig = match json {
        None => MppiConfig::default(),
        Some(s) => serde_json::from_str(s).map_err(|e| PyValueError::new_err(format!("invalid MPPI config: {e}")))?,
    };
    config.validate().map_err(agents_err)?;
    Ok(config)
}

fn parse_shape(json: &str) -> PyResult<Shape> {
    serde_json::from_str(json).map_err(|e| PyValueError::new_err(format!("invalid shape: {e}")))
}

/// A private copy of a Python `Env`: built from its `config_json`, synced from its `snapshot()`.
struct Mirror {
    sim: HalfFold,
}

impl Mirror {
    fn of(py: Python<'_>, env: &Bound<'_, PyAny>) -> PyResult<Self> {
        let json: String = env.getattr("config_json")?.extract()?;
        let config = EnvConfig::from_json(&json).map_err(|e| to_pyerr(py, e))?;
        let sim = enter_py(py, move || HalfFold::new(config))?.map_err(|e| to_pyerr(py, e))?;
        let mut mirror = Self { sim };
        mirror.sync(py, env)?;
        Ok(mirror)
    }

    fn sync(&mut self, py: Python<'_>, env: &Bound<'_, PyAny>) -> PyResult<()> {
        let bytes: Vec<u8> = env.call_method0("snapshot")?.extract()?;
        let snapshot = Snapshot::from_bytes(&bytes).map_err(|e| to_pyerr(py, e))?;
        self.sim.restore(&snapshot).map_err(|e| to_pyerr(py, e))
    }
}

fn array3(py: Python<'_>, v: [f32; 3]) -> Bound<'_, PyArray1<f32>> {
    v.to_vec().into_pyarray(py)
}

fn rows<'py>(py: Python<'py>, v: &[[f32; 3]]) -> Bound<'py, PyArray2<f32>> {
    Array2::from_shape_vec((v.len(), 3), v.as_flattened().to_vec()).expect("n x 3").into_pyarray(py)
}

fn vec3_of(name: &str, v: &[f32]) -> PyResult<[f32; 3]> {
    match v {
        [x, y, z] => Ok([*x, *y, *z]),
        _ => Err(PyValueError::new_err(format!("{name} must have 3 values, got {}", v.len()))),
    }
}

/// The fold geometry read from a Python `Env` at t = 0 (through its getters).
fn geometry_of_env(py: Python<'_>, env: &Bound<'_, PyAny>) -> PyResult<FoldGeometry> {
    let mirror = Mirror::of(py, env)?;
    Ok(FoldGeometry::of(&mirror.sim))
}

/// MPPI as in AdaFold (Algorithm 1, Eq. 3), ask/tell. Shapes: N candidates, L padded steps
/// (`H_t` sampled actions then place reaching), metres throughout.
///
/// `Mppi(start, place, *, config_json=None, seed=0, centre=(0, 0), action_norm=0.03,
/// bounds=((-0.3, -0.3, 0.01), (0.3, 0.3, 0.3)))`, or `Mppi.from_env(env, ...)`.
#[pyclass(module = "halffold._core", name = "Mppi")]
pub struct PyMppi {
    inner: Mppi,
}

#[pymethods]
impl PyMppi {
    #[new]
    #[pyo3(signature = (start, place, *, config_json=None, seed=0, centre=(0.0, 0.0), action_norm=0.03, bounds=([-0.3, -0.3, 0.01], [0.3, 0.3, 0.3])))]
    fn new(
        start: [f32; 3],
        place: [f32; 3],
        config_json: Option<&str>,
        seed: u64,
        centre: (f32, f32),
        action_norm: f32,
        bounds: ([f32; 3], [f32; 3]),
    ) -> PyResult<Self> {
        let config = parse_mppi(config_json)?;
        let g = FoldGeometry::new(start, place, [centre.0, centre.1], action_norm, Bounds { lo: bounds.0, hi: bounds.1 });
        Ok(Self { inner: Mppi::new(config, g, seed).map_err(agents_err)? })
    }

    /// A planner for the current episode of `env` (a `_core.Env`, just reset).
    #[staticmethod]
    #[pyo3(signature = (env, *, config_json=None, seed=0))]
    fn from_env(py: Python<'_>, env: &Bound<'_, PyAny>, config_json: Option<&str>, seed: u64) -> PyResult<Self> {
        let config = parse_mppi(config_json)?;
        let g = geometry_of_env(py, env)?;
        Ok(Self { inner: Mppi::new(config, g, seed).map_err(agents_err)? })
    }

    /// Starts a new episode (t = 0, mean re-initialised); with `env`, re-reads the geometry.
    #[pyo3(signature = (seed, env=None))]
    fn reset(&mut self, py: Python<'_>, seed: u64, env: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let g = match env {
            Some(e) => geometry_of_env(py, e)?,
            None => *self.inner.geometry(),
        };
        self.inner.reset(g, seed);
        Ok(())
    }

    /// The settings, as JSON.
    #[getter]
    fn config_json(&self) -> String {
        serde_json::to_string(self.inner.config()).expect("configs serialise")
    }

    /// t, control steps told so far.
    #[getter]
    fn step_index(&self) -> usize {
        self.inner.step_index()
    }

    /// `H_t = min(H, T − t)` (0 once the planned steps are over).
    #[getter]
    fn horizon(&self) -> usize {
        self.inner.horizon()
    }

    /// The current mean, (H_t, 3) metres.
    #[getter]
    fn mean<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        rows(py, self.inner.mean())
    }

    /// The last updated plan, (H, 3) metres.
    #[getter]
    fn plan<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        rows(py, self.inner.plan())
    }

    /// Weights of the last update, (N,).
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        self.inner.weights().to_vec().into_pyarray(py)
    }

    /// Effective sample size of the last update.
    #[getter]
    fn effective_samples(&self) -> f32 {
        self.inner.effective_samples()
    }

    /// Samples N candidates from `gripper`: `(actions (N, L, 3), paths (N, L, 3), lengths (N,),
    /// horizon)`. Padding: zero actions, repeated last positions.
    #[allow(clippy::type_complexity)]
    fn ask<'py>(
        &mut self,
        py: Python<'py>,
        gripper: PyReadonlyArray1<'py, f32>,
    ) -> PyResult<(Bound<'py, PyArray3<f32>>, Bound<'py, PyArray3<f32>>, Bound<'py, PyArray1<i64>>, usize)> {
        let g = vec3_of("gripper", gripper.as_slice()?)?;
        let c = self.inner.ask(g).map_err(agents_err)?;
        let (n, l) = (c.count, c.max_len);
        let actions = Array3::from_shape_vec((n, l, 3), c.actions.as_flattened().to_vec()).expect("n x l x 3");
        let paths = Array3::from_shape_vec((n, l, 3), c.paths.as_flattened().to_vec()).expect("n x l x 3");
        let lengths = Array1::from_iter(c.lengths.iter().map(|&x| x as i64));
        Ok((actions.into_pyarray(py), paths.into_pyarray(py), lengths.into_pyarray(py), c.horizon))
    }

    /// The paper's cost of the pending candidates from predicted upper halves `upper`
    /// (N, L, P, 3), the bottom reference (B, 3) and the t = 0 hull (V, 2): (N,) costs.
    fn cost<'py>(
        &self,
        py: Python<'py>,
        upper: PyReadonlyArray4<'py, f32>,
        bottom: PyReadonlyArray2<'py, f32>,
        hull: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let c = self.inner.pending().ok_or_else(|| PyRuntimeError::new_err("cost() needs a pending ask()"))?;
        let shape = upper.shape();
        if shape[0] != c.count || shape[1] != c.max_len || shape[3] != 3 {
            return Err(PyValueError::new_err(format!("upper must have shape ({}, {}, P, 3), got {:?}", c.count, c.max_len, shape)));
        }
        let costs = cost_of(py, &self.inner.config().cost, c.horizon, &c.lengths, c.max_len, &c.paths, &upper, &bottom, &hull)?;
        Ok(costs.into_pyarray(py))
    }

    /// Updates the mean from (N,) costs and returns the action to execute, (3,) metres.
    fn tell<'py>(&mut self, py: Python<'py>, costs: PyReadonlyArray1<'py, f32>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let a = self.inner.tell(costs.as_slice()?).map_err(agents_err)?;
        Ok(array3(py, a))
    }

    /// Eq. (3) without executing (another MPPI iteration at the same t): the updated plan.
    fn update<'py>(&mut self, py: Python<'py>, costs: PyReadonlyArray1<'py, f32>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let plan = self.inner.update(costs.as_slice()?).map_err(agents_err)?.to_vec();
        Ok(rows(py, &plan))
    }

    /// Open loop: the next action of the plan without re-planning (None once used up).
    fn advance<'py>(&mut self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f32>>> {
        self.inner.advance().map(|a| array3(py, a))
    }

    /// A straight step of at most v from `gripper` towards the place, (3,) metres.
    fn straight_step<'py>(&self, py: Python<'py>, gripper: PyReadonlyArray1<'py, f32>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let g = vec3_of("gripper", gripper.as_slice()?)?;
        Ok(array3(py, self.inner.straight_step(g)))
    }

    fn __repr__(&self) -> String {
        let c = self.inner.config();
        format!("Mppi(N={}, H={}, T={}, t={}, lambda={}, covariance={})", c.candidates, c.horizon, c.planned_steps, self.inner.step_index(), c.temperature, c.covariance)
    }
}

#[allow(clippy::too_many_arguments)]
fn cost_of(
    py: Python<'_>,
    cost: &CostConfig,
    horizon: usize,
    lengths: &[usize],
    max_len: usize,
    paths: &[[f32; 3]],
    upper: &PyReadonlyArray4<'_, f32>,
    bottom: &PyReadonlyArray2<'_, f32>,
    hull: &PyReadonlyArray2<'_, f32>,
) -> PyResult<Vec<f32>> {
    let points = upper.shape()[2];
    if bottom.shape()[1] != 3 || hull.shape()[1] != 2 {
        return Err(PyValueError::new_err("bottom must be (B, 3) and hull (V, 2)"));
    }
    let bottom: Vec<[f32; 3]> = bottom.as_array().rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect();
    let hull = ConvexHull { vertices: hull.as_array().rows().into_iter().map(|r| [r[0], r[1]]).collect() };
    // The predictions are read in place (no copy) when contiguous.
    let copied: Vec<f32>;
    let flat: &[f32] = match upper.as_slice() {
        Ok(s) => s,
        Err(_) => {
            copied = upper.as_array().iter().copied().collect();
            &copied
        }
    };
    let (upper, _) = flat.as_chunks::<3>();
    let cost = *cost;
    enter_py(py, move || {
        let inputs = CostInputs { horizon, lengths, max_len, paths, upper, points, bottom: &bottom, hull: &hull };
        batch_cost(&cost, &inputs)
    })?
    .map_err(agents_err)
}

/// The paper's batched cost: `upper` (N, L, P, 3) predicted upper halves, `paths` (N, L, 3)
/// gripper positions, `lengths` (N,), `horizon` H_t, `bottom` (B, 3), `hull` (V, 2) → (N,).
#[pyfunction]
#[pyo3(signature = (upper, paths, lengths, horizon, bottom, hull, cost_json=None))]
#[allow(clippy::too_many_arguments)]
fn mppi_batch_cost<'py>(
    py: Python<'py>,
    upper: PyReadonlyArray4<'py, f32>,
    paths: PyReadonlyArray3Like<'py>,
    lengths: PyReadonlyArray1<'py, i64>,
    horizon: usize,
    bottom: PyReadonlyArray2<'py, f32>,
    hull: PyReadonlyArray2<'py, f32>,
    cost_json: Option<&str>,
) -> PyResult<Bound<'py, PyArray1<f32>>> {
    let cost: CostConfig = match cost_json {
        None => CostConfig::default(),
        Some(s) => serde_json::from_str(s).map_err(|e| PyValueError::new_err(format!("invalid cost config: {e}")))?,
    };
    cost.validate().map_err(agents_err)?;
    let shape = upper.shape();
    let (n, l) = (shape[0], shape[1]);
    let pshape = paths.shape();
    if pshape != [n, l, 3] || shape[3] != 3 {
        return Err(PyValueError::new_err(format!("upper must be (N, L, P, 3) and paths (N, L, 3); got {shape:?} and {pshape:?}")));
    }
    let lengths: Vec<usize> = lengths.as_slice()?.iter().map(|&x| x.max(0) as usize).collect();
    let flat: Vec<f32> = paths.as_array().iter().copied().collect();
    let paths: Vec<[f32; 3]> = flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let costs = cost_of(py, &cost, horizon, &lengths, l, &paths, &upper, &bottom, &hull)?;
    Ok(costs.into_pyarray(py))
}

type PyReadonlyArray3Like<'py> = numpy::PyReadonlyArray3<'py, f32>;

/// The MPPI weights of Eq. (3) for (N,) costs at temperature λ (shifted by the minimum).
#[pyfunction]
fn mppi_weights<'py>(py: Python<'py>, costs: PyReadonlyArray1<'py, f32>, temperature: f32) -> PyResult<Bound<'py, PyArray1<f32>>> {
    Ok(halffold_agents::mppi_weights(costs.as_slice()?, temperature).into_pyarray(py))
}

/// The gripper positions (K, 3) along a fixed shape (JSON, e.g. `{"kind": "triangular",
/// "height": 0.08}`) for the current episode of `env`; `reference_split` cuts legs as the
/// reference code does (`int(len / v)` steps).
#[pyfunction]
#[pyo3(signature = (env, shape_json, reference_split=false))]
fn fixed_path<'py>(py: Python<'py>, env: &Bound<'py, PyAny>, shape_json: &str, reference_split: bool) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let shape = parse_shape(shape_json)?;
    let g = geometry_of_env(py, env)?;
    let split = if reference_split { Split::Reference } else { Split::AtMostV };
    Ok(rows(py, &shape.path(&g, split)))
}

/// The reference code's grid of fixed shapes (71), as JSON.
#[pyfunction]
fn reference_grid_json() -> String {
    serde_json::to_string(&halffold_baselines::reference_grid()).expect("shapes serialise")
}

/// A Rust policy acting on a Python `Env`: `Agent.triangular(env)`, `Agent.fixed(env,
/// shape_json)`, `Agent.random(env, seed)`, `Agent.oracle(env, config_json, seed)`. `reset(env)`
/// after each env reset, `act(env)` → (3,) metres; both read the env's true state.
#[pyclass(module = "halffold._core", name = "Agent")]
pub struct PyAgent {
    policy: Box<dyn Policy + Send + Sync>,
    mirror: Mirror,
}

impl PyAgent {
    fn make(py: Python<'_>, env: &Bound<'_, PyAny>, policy: Box<dyn Policy + Send + Sync>) -> PyResult<Self> {
        Ok(Self { policy, mirror: Mirror::of(py, env)? })
    }
}

#[pymethods]
impl PyAgent {
    /// The paper's Triangular path (apex at the xy midpoint, 0.08 m up).
    #[staticmethod]
    fn triangular(py: Python<'_>, env: &Bound<'_, PyAny>) -> PyResult<Self> {
        Self::make(py, env, Box::new(FixedShape::triangular()))
    }

    /// A fixed shape (JSON, see `reference_grid_json`).
    #[staticmethod]
    #[pyo3(signature = (env, shape_json, reference_split=false))]
    fn fixed(py: Python<'_>, env: &Bound<'_, PyAny>, shape_json: &str, reference_split: bool) -> PyResult<Self> {
        let split = if reference_split { Split::Reference } else { Split::AtMostV };
        Self::make(py, env, Box::new(FixedShape::with_split(parse_shape(shape_json)?, split)))
    }

    /// The Random baseline: `steps` (T = 12) constrained random actions, then straight to the place.
    #[staticmethod]
    #[pyo3(signature = (env, seed=0, steps=12))]
    fn random(py: Python<'_>, env: &Bound<'_, PyAny>, seed: u64, steps: usize) -> PyResult<Self> {
        Self::make(py, env, Box::new(RandomPolicy::with_steps(seed, steps)))
    }

    /// AdaFold-Oracle: MPPI with the simulator itself as the model (rollouts in parallel).
    #[staticmethod]
    #[pyo3(signature = (env, config_json=None, seed=0))]
    fn oracle(py: Python<'_>, env: &Bound<'_, PyAny>, config_json: Option<&str>, seed: u64) -> PyResult<Self> {
        let agent = OracleAgent::new(parse_mppi(config_json)?, seed).map_err(agents_err)?;
        Self::make(py, env, Box::new(agent))
    }

    /// Starts an episode: call after `env.reset(...)`.
    fn reset(&mut self, py: Python<'_>, env: &Bound<'_, PyAny>) -> PyResult<()> {
        self.mirror.sync(py, env)?;
        let (policy, sim) = (&mut self.policy, &self.mirror.sim);
        enter_py(py, move || policy.reset(sim))
    }

    /// The next action for `env`'s current state, (3,) metres.
    fn act<'py>(&mut self, py: Python<'py>, env: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        self.mirror.sync(py, env)?;
        if self.mirror.sim.is_done() {
            return Err(to_pyerr(py, halffold_env::Error::EpisodeOver));
        }
        let (policy, sim) = (&mut self.policy, &self.mirror.sim);
        let a = enter_py(py, move || policy.act(sim))?;
        Ok(array3(py, a))
    }

    /// The policy's name.
    #[getter]
    fn name(&self) -> String {
        self.policy.name()
    }

    fn __repr__(&self) -> String {
        format!("Agent({})", self.policy.name())
    }
}
