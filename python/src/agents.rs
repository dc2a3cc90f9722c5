//! Planning agents exposed to Python: the MPPI planner's ask/tell, the paper's batched cost,
//! and the Rust policies (Triangular, Random, fixed shapes, AdaFold-Oracle) over an `Env`.
//!
//! Rust policies act on the caller's `Env` directly (they borrow its simulator state, no copy)
//! and return actions in the env's [-1, 1] units. The planner's ask/tell speaks metres, as
//! models do.

use halffold_agents::{
    batch_cost, simulate_candidates, CostConfig, CostInputs, Misspecification, Mppi, MppiConfig, OracleAgent,
};
use halffold_baselines::{FixedShape, RandomPolicy, Shape, Split};
use halffold_env::{Bounds, FoldGeometry, Policy};
use halffold_env::{ConvexHull, Error, HalfFold};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray4,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;

use crate::env::Env;
use crate::errors::{enter, BindResult};
use crate::vector::Batch;

/// Adds the agents' classes to `halffold._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMppi>()?;
    m.add_class::<PyAgent>()?;
    m.add_function(wrap_pyfunction!(mppi_batch_cost, m)?)?;
    m.add_function(wrap_pyfunction!(mppi_weights, m)?)?;
    m.add_function(wrap_pyfunction!(fold_ious, m)?)?;
    m.add_function(wrap_pyfunction!(convex_hull, m)?)?;
    m.add_function(wrap_pyfunction!(fixed_path, m)?)?;
    m.add_function(wrap_pyfunction!(reference_grid_json, m)?)?;
    m.add("MPPI_DEFAULT_CONFIG", serde_json::to_string(&MppiConfig::default()).expect("configs serialise"))?;
    Ok(())
}

/// The planner's settings (JSON; None: the defaults), parsed with errors naming the field. The
/// planner (or the oracle) validates them once, when made.
fn parse_mppi(json: Option<&str>) -> BindResult<MppiConfig> {
    Ok(json.map(MppiConfig::from_json).transpose()?.unwrap_or_default())
}

fn parse_shape(json: &str) -> BindResult<Shape> {
    Ok(serde_json::from_str(json).map_err(|e| Error::config("shape", format!("invalid shape: {e}")))?)
}

fn array3(py: Python<'_>, v: [f32; 3]) -> Bound<'_, PyArray1<f32>> {
    v.to_vec().into_pyarray(py)
}

fn rows<'py>(py: Python<'py>, v: &[[f32; 3]]) -> Bound<'py, PyArray2<f32>> {
    Array2::from_shape_vec((v.len(), 3), v.as_flattened().to_vec()).expect("n x 3").into_pyarray(py)
}

fn vec3_of(name: &'static str, v: &[f32]) -> BindResult<[f32; 3]> {
    match v {
        [x, y, z] => Ok([*x, *y, *z]),
        _ => Err(halffold_agents::Error::shape(name, "3", v.len()).into()),
    }
}

/// The fold geometry of `env`'s current episode.
fn geometry_of_env(env: &Env) -> FoldGeometry {
    FoldGeometry::of(env.inner.task())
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
    ) -> BindResult<Self> {
        let config = parse_mppi(config_json)?;
        let g =
            FoldGeometry::new(start, place, [centre.0, centre.1], action_norm, Bounds { lo: bounds.0, hi: bounds.1 });
        Ok(Self { inner: Mppi::new(config, g, seed)? })
    }

    /// A planner for the current episode of `env` (a `_core.Env`, just reset).
    #[staticmethod]
    #[pyo3(signature = (env, *, config_json=None, seed=0))]
    fn from_env(env: PyRef<'_, Env>, config_json: Option<&str>, seed: u64) -> BindResult<Self> {
        let config = parse_mppi(config_json)?;
        Ok(Self { inner: Mppi::new(config, geometry_of_env(&env), seed)? })
    }

    /// Starts a new episode (t = 0, mean re-initialised); with `env`, re-reads the geometry.
    #[pyo3(signature = (seed, env=None))]
    fn reset(&mut self, seed: u64, env: Option<PyRef<'_, Env>>) -> BindResult<()> {
        let g = match env {
            Some(e) => geometry_of_env(&e),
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
    ) -> BindResult<(Bound<'py, PyArray3<f32>>, Bound<'py, PyArray3<f32>>, Bound<'py, PyArray1<i64>>, usize)> {
        let g = vec3_of("gripper", gripper.as_slice()?)?;
        let c = self.inner.ask(g)?;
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
    ) -> BindResult<Bound<'py, PyArray1<f32>>> {
        let c = self.inner.pending().ok_or(halffold_agents::Error::Protocol("cost() needs a pending ask()"))?;
        let shape = upper.shape();
        if shape[0] != c.count || shape[1] != c.max_len || shape[3] != 3 {
            let expected = format!("({}, {}, P, 3), got {:?}", c.count, c.max_len, shape);
            return Err(halffold_agents::Error::Shape { what: "upper", expected, got: shape.iter().product() }.into());
        }
        let costs =
            cost_of(py, &self.inner.config().cost, c.horizon, &c.lengths, c.max_len, &c.paths, &upper, &bottom, &hull)?;
        Ok(costs.into_pyarray(py))
    }

    /// Updates the mean from (N,) costs and returns the action to execute, (3,) metres.
    fn tell<'py>(
        &mut self,
        py: Python<'py>,
        costs: PyReadonlyArray1<'py, f32>,
    ) -> BindResult<Bound<'py, PyArray1<f32>>> {
        let a = self.inner.tell(costs.as_slice()?)?;
        Ok(array3(py, a))
    }

    /// Eq. (3) without executing (another MPPI iteration at the same t): the updated plan.
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        costs: PyReadonlyArray1<'py, f32>,
    ) -> BindResult<Bound<'py, PyArray2<f32>>> {
        let plan = self.inner.update(costs.as_slice()?)?.to_vec();
        Ok(rows(py, &plan))
    }

    /// The pending candidates rolled out on clones of `env`'s true state (the oracle's rollouts):
    /// `(costs (N,), final_ious (N,), positions (N, P, 3))`, the cost J, the fold IoU after place
    /// reaching and every particle's final position. The planner's state is unchanged: this is
    /// what a learned model's scores of the same candidates are judged against. `elastic`,
    /// `bending` (N/m), `noise` and `shift` (metres, seeded by `seed`) misspecify the simulator:
    /// the true state with another cloth, with Gaussian noise on each free particle's position,
    /// or with the free particles translated together.
    #[allow(clippy::type_complexity, clippy::too_many_arguments)]
    #[pyo3(signature = (env, *, elastic=None, bending=None, noise=0.0, shift=0.0, seed=0))]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        env: PyRef<'py, Env>,
        elastic: Option<f32>,
        bending: Option<f32>,
        noise: f32,
        shift: f32,
        seed: u64,
    ) -> BindResult<(Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<f32>>, Bound<'py, PyArray3<f32>>)> {
        let c = self.inner.pending().ok_or(halffold_agents::Error::Protocol("simulate() needs a pending ask()"))?;
        let (task, cost, geometry) = (env.inner.task(), self.inner.config().cost, *self.inner.geometry());
        let wrong = Misspecification { elastic, bending, noise, shift, seed };
        // None misspecified is the true state itself, bit for bit (one clone more than the rollouts' own).
        let sims = enter(py, move || simulate_candidates(&wrong.apply(task)?, c, &cost, &geometry))?;
        let p = sims.first().map_or(0, |s| s.positions.len());
        let costs = Array1::from_iter(sims.iter().map(|s| s.cost));
        let ious = Array1::from_iter(sims.iter().map(|s| s.final_iou));
        let flat: Vec<f32> = sims.iter().flat_map(|s| s.positions.as_flattened().iter().copied()).collect();
        let positions = Array3::from_shape_vec((sims.len(), p, 3), flat).expect("n x p x 3");
        Ok((costs.into_pyarray(py), ious.into_pyarray(py), positions.into_pyarray(py)))
    }

    /// Open loop: the next action of the plan without re-planning (None once used up).
    fn advance<'py>(&mut self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f32>>> {
        self.inner.advance().map(|a| array3(py, a))
    }

    /// A straight step of at most v from `gripper` towards the place, (3,) metres.
    fn straight_step<'py>(
        &self,
        py: Python<'py>,
        gripper: PyReadonlyArray1<'py, f32>,
    ) -> BindResult<Bound<'py, PyArray1<f32>>> {
        let g = vec3_of("gripper", gripper.as_slice()?)?;
        Ok(array3(py, self.inner.straight_step(g)))
    }

    fn __repr__(&self) -> String {
        let c = self.inner.config();
        format!(
            "Mppi(N={}, H={}, T={}, t={}, lambda={}, covariance={})",
            c.candidates,
            c.horizon,
            c.planned_steps,
            self.inner.step_index(),
            c.temperature,
            c.covariance
        )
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
) -> BindResult<Vec<f32>> {
    let points = upper.shape()[2];
    if bottom.shape()[1] != 3 {
        return Err(halffold_agents::Error::shape("bottom", "(B, 3)", bottom.shape()[1]).into());
    }
    if hull.shape()[1] != 2 {
        return Err(halffold_agents::Error::shape("hull", "(V, 2)", hull.shape()[1]).into());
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
    enter(py, move || {
        let inputs = CostInputs { horizon, lengths, max_len, paths, upper, points, bottom: &bottom, hull: &hull };
        batch_cost(&cost, &inputs)
    })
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
) -> BindResult<Bound<'py, PyArray1<f32>>> {
    let cost = cost_json.map(CostConfig::from_json).transpose()?.unwrap_or_default();
    cost.validate()?;
    let shape = upper.shape();
    let (n, l) = (shape[0], shape[1]);
    let pshape = paths.shape();
    if pshape != [n, l, 3] || shape[3] != 3 {
        let expected = format!("(N, L, 3) matching upper (N, L, P, 3) = {shape:?}, got {pshape:?}");
        return Err(halffold_agents::Error::Shape { what: "paths", expected, got: pshape.iter().product() }.into());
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
fn mppi_weights<'py>(
    py: Python<'py>,
    costs: PyReadonlyArray1<'py, f32>,
    temperature: f32,
) -> BindResult<Bound<'py, PyArray1<f32>>> {
    Ok(halffold_agents::mppi_weights(costs.as_slice()?, temperature).into_pyarray(py))
}

/// The gripper positions (K, 3) along a fixed shape (JSON, e.g. `{"kind": "triangular",
/// "height": 0.08}`) for the current episode of `env`; `reference_split` cuts legs as the
/// reference code does (`int(len / v)` steps).
#[pyfunction]
#[pyo3(signature = (env, shape_json, reference_split=false))]
fn fixed_path<'py>(
    py: Python<'py>,
    env: PyRef<'py, Env>,
    shape_json: &str,
    reference_split: bool,
) -> BindResult<Bound<'py, PyArray2<f32>>> {
    let shape = parse_shape(shape_json)?;
    let g = geometry_of_env(&env);
    let split = if reference_split { Split::Reference } else { Split::AtMostV };
    Ok(rows(py, &shape.path(&g, split)))
}

/// The reference code's grid of fixed shapes (71), as JSON.
#[pyfunction]
fn reference_grid_json() -> String {
    serde_json::to_string(&halffold_baselines::reference_grid()).expect("shapes serialise")
}

/// A Rust policy acting on a `_core.Env` (or env `index` of a `_core.Batch`):
/// `Agent.triangular(env)`, `Agent.fixed(env, shape_json)`, `Agent.random(env, seed)`,
/// `Agent.oracle(env, config_json, seed)`. `reset(env)` after each env reset, `act(env)` → (3,)
/// in the env's [-1, 1] units (in metres with `metres=True`); both read the env's true state in
/// place.
#[pyclass(module = "halffold._core", name = "Agent")]
pub struct PyAgent {
    policy: Box<dyn Policy + Send + Sync>,
}

impl PyAgent {
    fn make(_env: &Bound<'_, PyAny>, policy: Box<dyn Policy + Send + Sync>) -> BindResult<Self> {
        Ok(Self { policy })
    }
}

/// The env an agent acts on: a `_core.Env`, or env `index` of a `_core.Batch`.
enum Host<'py> {
    Env(PyRef<'py, Env>),
    Batch(PyRef<'py, Batch>, usize),
}

impl<'py> Host<'py> {
    fn of(env: &Bound<'py, PyAny>, index: Option<usize>) -> BindResult<Self> {
        if let Ok(batch) = env.cast::<Batch>() {
            return Ok(Self::Batch(batch.borrow(), index.unwrap_or(0)));
        }
        if index.is_some() {
            return Err(Error::config("index", "is for a Batch; an Env is one environment").into());
        }
        Ok(Self::Env(env.cast::<Env>().map_err(PyErr::from)?.borrow()))
    }

    fn task(&self) -> BindResult<&HalfFold> {
        Ok(match self {
            Self::Env(e) => e.inner.task(),
            Self::Batch(b, i) => b.inner().env(*i)?.task(),
        })
    }
}

#[pymethods]
impl PyAgent {
    /// The paper's Triangular path (apex at the xy midpoint, 0.08 m up).
    #[staticmethod]
    fn triangular(env: &Bound<'_, PyAny>) -> BindResult<Self> {
        Self::make(env, Box::new(FixedShape::triangular()))
    }

    /// A fixed shape (JSON, see `reference_grid_json`).
    #[staticmethod]
    #[pyo3(signature = (env, shape_json, reference_split=false))]
    fn fixed(env: &Bound<'_, PyAny>, shape_json: &str, reference_split: bool) -> BindResult<Self> {
        let split = if reference_split { Split::Reference } else { Split::AtMostV };
        Self::make(env, Box::new(FixedShape::with_split(parse_shape(shape_json)?, split)))
    }

    /// The Random baseline: `steps` (T = 12) constrained random actions, then straight to the
    /// place; its next episode is episode `episode` of `seed`'s streams (0: the first).
    #[staticmethod]
    #[pyo3(signature = (env, seed=0, steps=12, episode=0))]
    fn random(env: &Bound<'_, PyAny>, seed: u64, steps: usize, episode: u64) -> BindResult<Self> {
        Self::make(env, Box::new(RandomPolicy::with_steps(seed, steps).at_episode(episode)))
    }

    /// AdaFold-Oracle: MPPI with the simulator itself as the model (rollouts in parallel).
    #[staticmethod]
    #[pyo3(signature = (env, config_json=None, seed=0))]
    fn oracle(env: &Bound<'_, PyAny>, config_json: Option<&str>, seed: u64) -> BindResult<Self> {
        let agent = OracleAgent::new(parse_mppi(config_json)?, seed)?;
        Self::make(env, Box::new(agent))
    }

    /// Starts an episode: call after `env.reset(...)` (`index`: env `index` of a `Batch`).
    #[pyo3(signature = (env, index=None))]
    fn reset(&mut self, py: Python<'_>, env: &Bound<'_, PyAny>, index: Option<usize>) -> BindResult<()> {
        let host = Host::of(env, index)?;
        let (policy, task) = (&mut self.policy, host.task()?);
        enter(py, move || {
            policy.reset(task);
            Ok::<_, Error>(())
        })
    }

    /// The next action for `env`'s current state (`index`: env `index` of a `Batch`), (3,) in
    /// [-1, 1] units, or the displacement in metres with `metres=True`.
    #[pyo3(signature = (env, index=None, *, metres=false))]
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        env: &Bound<'py, PyAny>,
        index: Option<usize>,
        metres: bool,
    ) -> BindResult<Bound<'py, PyArray1<f32>>> {
        let host = Host::of(env, index)?;
        let task = host.task()?;
        if task.is_done() {
            return Err(Error::EpisodeOver.into());
        }
        let v = if metres { 1.0 } else { task.config().task.action_norm };
        let policy = &mut self.policy;
        let a = enter(py, move || Ok::<_, Error>(policy.act(task)))?;
        Ok(array3(py, a.map(|x| x / v)))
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

/// The fold IoU (the env's metric, cell `cell` m) of each of N clouds `upper` (N, P, 3) against
/// one bottom (B, 3): (N,), in parallel. What a predicted state's IoU is, scored as the env scores.
#[pyfunction]
#[pyo3(signature = (upper, bottom, cell=halffold_env::FOLD_IOU_CELL))]
fn fold_ious<'py>(
    py: Python<'py>,
    upper: numpy::PyReadonlyArray3<'py, f32>,
    bottom: PyReadonlyArray2<'py, f32>,
    cell: f32,
) -> BindResult<Bound<'py, PyArray1<f32>>> {
    use rayon::prelude::*;
    if upper.shape()[2] != 3 {
        return Err(halffold_agents::Error::shape("upper", "(N, P, 3)", upper.shape()[2]).into());
    }
    if bottom.shape()[1] != 3 {
        return Err(halffold_agents::Error::shape("bottom", "(B, 3)", bottom.shape()[1]).into());
    }
    if !(cell.is_finite() && cell > 0.0) {
        return Err(Error::config("cell", format!("must be a positive number of metres, got {cell}")).into());
    }
    let p = upper.shape()[1];
    let flat: Vec<f32> = upper.as_array().iter().copied().collect();
    let bottom: Vec<[f32; 3]> = bottom.as_array().rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect();
    let ious = enter(py, move || {
        let (clouds, _) = flat.as_chunks::<3>();
        Ok::<_, Error>(
            clouds.par_chunks(p.max(1)).map(|c| halffold_env::fold_iou(c, &bottom, cell)).collect::<Vec<f32>>(),
        )
    })?;
    Ok(ious.into_pyarray(py))
}

/// The convex hull of the xy projections of `points` (P, 3), counter-clockwise, (V, 2): the hull
/// an agent computes from its t = 0 observation (the env's own `hull` is that of its particles).
#[pyfunction]
fn convex_hull<'py>(py: Python<'py>, points: PyReadonlyArray2<'py, f32>) -> BindResult<Bound<'py, PyArray2<f32>>> {
    if points.shape()[1] != 3 {
        return Err(halffold_agents::Error::shape("points", "(P, 3)", points.shape()[1]).into());
    }
    let pts: Vec<[f32; 3]> = points.as_array().rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect();
    let hull = ConvexHull::of(&pts);
    Ok(Array2::from_shape_vec((hull.vertices.len(), 2), hull.vertices.as_flattened().to_vec())
        .expect("v x 2")
        .into_pyarray(py))
}
