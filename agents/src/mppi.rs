//! MPPI as in AdaFold (Algorithm 1, Eq. 3), with an ask/tell interface so that any model of the
//! cloth (the simulator, a torch network in Python) plugs in without copying the planner.
//!
//! Symbols, as in the paper and `pytorch_mppi`:
//! - N: candidates per control step ([`MppiConfig::candidates`]);
//! - H: horizon ([`MppiConfig::horizon`]); T: planned actions per episode
//!   ([`MppiConfig::planned_steps`]); at control step t the horizon shrinks to
//!   `H_t = min(H, T − t)`, and after T actions the gripper goes straight to the place;
//! - L: the padded length of a candidate (`H_t` sampled actions + place reaching);
//! - actions are 3-D displacements in metres of norm v ([`FoldGeometry::action_norm`]).
//!
//! One control step is `ask(gripper)` → [`Candidates`] (N x L actions and gripper paths), the
//! model predicts and the cost scores them (N costs), then `tell(costs)` → the action to
//! execute. `tell` weights the candidates by `exp(−(J − min J)/λ)` ([`mppi_weights`]), averages
//! their sampled actions per step (Eq. 3), scales each average back to norm v, and keeps the
//! un-executed tail as the next mean (warm start).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use halffold_baselines::{Shape, Split};
use halffold_env::math::{add, norm, scale};
use halffold_env::{actions_along, constrained_action, straight_step, FoldGeometry, REACH_TOLERANCE};

use crate::cost::CostConfig;
use crate::error::{Error, Result};
use crate::sampling::{sample_candidates, Candidates};

/// How the mean of the sampling Gaussian starts (the paper's ablation; zero is its default).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MeanInit {
    /// Zero mean: the first candidates point uniformly over the half-sphere facing the place.
    #[default]
    Zero,
    /// One constrained random trajectory (drawn from the planner's seed).
    Random,
    /// The Triangular path's actions (zero-padded to T).
    Triangular,
}

/// Settings of the planner. Defaults are the paper's (N = 100, H = 12, T = 12, λ = 0.01,
/// Σ = 0.01·I, w1 = 1, w2 = 0.03, β = 0.5), with Σ in units of (a/v)²: see `docs/DESIGN.md`
/// ("MPPI units").
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MppiConfig {
    /// N, candidates per control step (default 100).
    pub candidates: usize,
    /// H, the horizon (default 12).
    pub horizon: usize,
    /// T, planned actions per episode before the straight completion (default 12).
    pub planned_steps: usize,
    /// λ, the temperature, in units of the cost J (default 0.01).
    pub temperature: f32,
    /// Σ = `covariance` · I, the covariance of the perturbation of the normalised action a/v
    /// (dimensionless, default 0.01: a standard deviation of 0.1·v = 3 mm per axis for
    /// v = 0.03 m). The reference code's σ = 0.01 m is `covariance` = (0.01/v)² ≈ 0.111.
    pub covariance: f32,
    /// The cost J's weights.
    pub cost: CostConfig,
    /// Place reaching extends candidates until this close to the place, in metres (default 0.024).
    pub reach_tolerance: f32,
    /// Initial mean (default zero).
    pub init: MeanInit,
    /// Plan once at t = 0 and execute the plan open loop (AdaFold-OL; default false).
    pub open_loop: bool,
    /// Rejections before an action falls back to v·d_pp (default 1000).
    pub max_tries: usize,
}

impl Default for MppiConfig {
    fn default() -> Self {
        Self {
            candidates: 100,
            horizon: 12,
            planned_steps: 12,
            temperature: 0.01,
            covariance: 0.01,
            cost: CostConfig::default(),
            reach_tolerance: REACH_TOLERANCE,
            init: MeanInit::Zero,
            open_loop: false,
            max_tries: 1000,
        }
    }
}

/// The integer settings and their allowed ranges (inclusive; `usize::MAX`: no upper bound), in
/// the order [`MppiConfig::validate`] checks them.
const COUNTS: [(&str, usize, usize); 4] = [
    ("candidates", 1, usize::MAX),
    ("horizon", 1, usize::MAX),
    ("max_tries", 1, usize::MAX),
    ("planned_steps", 0, 1000),
];

/// `must be an integer >= 1` / `must be an integer in [0, 1000]`.
fn count_range(lo: usize, hi: usize) -> String {
    if hi == usize::MAX {
        format!("must be an integer >= {lo}")
    } else {
        format!("must be an integer in [{lo}, {hi}]")
    }
}

impl MppiConfig {
    /// Parses settings from JSON (missing fields take the defaults) with every error naming its
    /// field: `{"candidates": -3}` is "`candidates` must be an integer >= 1, got -3", a nested
    /// cost weight `cost.w1`. Not validated: [`Mppi::new`] and [`crate::OracleAgent::new`] do
    /// that, once.
    pub fn from_json(json: &str) -> Result<Self> {
        let value: serde_json::Value =
            serde_json::from_str(json).map_err(|e| Error::config("config", format!("is not valid JSON: {e}")))?;
        // A count that is not a non-negative integer cannot become a usize: say what it may be.
        for (field, lo, hi) in COUNTS {
            if let Some(v) = value.get(field) {
                if v.as_u64().is_none() {
                    return Err(Error::config(field, format!("{}, got {v}", count_range(lo, hi))));
                }
            }
        }
        crate::error::parse(value, "")
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        let values = [self.candidates, self.horizon, self.max_tries, self.planned_steps];
        for ((field, lo, hi), value) in COUNTS.into_iter().zip(values) {
            if !(lo..=hi).contains(&value) {
                return Err(Error::config(field, format!("{}, got {value}", count_range(lo, hi))));
            }
        }
        for (field, value) in [
            ("temperature", self.temperature),
            ("covariance", self.covariance),
            ("reach_tolerance", self.reach_tolerance),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::config(field, format!("must be finite and > 0, got {value}")));
            }
        }
        self.cost.validate()
    }

    /// Standard deviation of the sampling noise per axis, in metres, for action norm `v`.
    pub fn sigma(&self, v: f32) -> f32 {
        self.covariance.sqrt() * v
    }
}

/// The MPPI weights of Eq. (3): `w_n = exp(−(J_n − min J)/λ) / Σ_m exp(−(J_m − min J)/λ)`.
/// Shifting by the minimum keeps every exponent ≤ 0, so any finite costs are safe; computed in
/// f64. Non-finite costs (NaN, ±inf) get weight 0; if no cost is finite the weights are uniform.
pub fn mppi_weights(costs: &[f32], temperature: f32) -> Vec<f32> {
    let finite = |c: f32| c.is_finite();
    let min = costs.iter().copied().filter(|c| finite(*c)).fold(f64::INFINITY, |m, c| m.min(c as f64));
    if !min.is_finite() {
        let n = costs.len().max(1) as f32;
        return vec![1.0 / n; costs.len()];
    }
    let lambda = temperature as f64;
    let raw: Vec<f64> =
        costs.iter().map(|&c| if finite(c) { (-(c as f64 - min) / lambda).exp() } else { 0.0 }).collect();
    let sum: f64 = raw.iter().sum(); // >= 1: the minimum contributes exp(0)
    raw.iter().map(|w| (w / sum) as f32).collect()
}

/// The planner: its mean plan, its random stream and the pending candidates of an `ask`.
#[derive(Clone, Debug)]
pub struct Mppi {
    config: MppiConfig,
    geometry: FoldGeometry,
    rng: ChaCha8Rng,
    /// The initial mean over the whole episode (T actions): the warm start pads from it.
    init_plan: Vec<[f32; 3]>,
    /// The current mean, `H_t` actions.
    mean: Vec<[f32; 3]>,
    /// The last updated plan `a*_{t:t+H_t}` (its first action was executed).
    plan: Vec<[f32; 3]>,
    weights: Vec<f32>,
    t: usize,
    pending: Option<Candidates>,
}

impl Mppi {
    /// A planner for the fold `geometry` (read at t = 0), seeded.
    pub fn new(config: MppiConfig, geometry: FoldGeometry, seed: u64) -> Result<Self> {
        config.validate()?;
        Ok(Self::validated(config, geometry, seed))
    }

    /// [`Mppi::new`] of a config already validated (the oracle's, once per agent).
    pub(crate) fn validated(config: MppiConfig, geometry: FoldGeometry, seed: u64) -> Self {
        let mut mppi = Self {
            config,
            geometry,
            rng: ChaCha8Rng::seed_from_u64(seed),
            init_plan: vec![],
            mean: vec![],
            plan: vec![],
            weights: vec![],
            t: 0,
            pending: None,
        };
        mppi.reset(geometry, seed);
        mppi
    }

    /// Starts a new episode: t = 0, the mean re-initialised, the stream reseeded.
    pub fn reset(&mut self, geometry: FoldGeometry, seed: u64) {
        self.geometry = geometry;
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.t = 0;
        self.pending = None;
        self.plan.clear();
        self.weights.clear();
        let big_t = self.config.planned_steps;
        let g = &self.geometry;
        self.init_plan = match self.config.init {
            MeanInit::Zero => vec![[0.0; 3]; big_t],
            MeanInit::Random => {
                let mut p = g.start;
                (0..big_t)
                    .map(|_| {
                        let a = constrained_action(
                            &mut self.rng,
                            [0.0; 3],
                            1.0,
                            g.direction,
                            g.action_norm,
                            p,
                            &g.bounds,
                            self.config.max_tries,
                        );
                        p = add(p, a);
                        a
                    })
                    .collect()
            }
            MeanInit::Triangular => {
                let mut a = actions_along(g.start, &Shape::TRIANGULAR.path(g, Split::AtMostV));
                a.resize(big_t, [0.0; 3]);
                a
            }
        };
        self.mean = self.init_plan[..self.horizon()].to_vec();
    }

    /// The settings.
    pub fn config(&self) -> &MppiConfig {
        &self.config
    }

    /// The fold's geometry.
    pub fn geometry(&self) -> &FoldGeometry {
        &self.geometry
    }

    /// t: control steps told so far this episode.
    pub fn step_index(&self) -> usize {
        self.t
    }

    /// `H_t = min(H, T − t)`: the actions the next `ask` samples (0 once the planned steps are over).
    pub fn horizon(&self) -> usize {
        self.config.horizon.min(self.config.planned_steps.saturating_sub(self.t))
    }

    /// The current mean (`H_t` actions, metres): the warm-started nominal plan.
    pub fn mean(&self) -> &[[f32; 3]] {
        &self.mean
    }

    /// The last updated plan `a*_{t:t+H_t}` (its first action is the one `tell` returned).
    pub fn plan(&self) -> &[[f32; 3]] {
        &self.plan
    }

    /// The weights of the last `tell` (N values summing to 1).
    pub fn weights(&self) -> &[f32] {
        &self.weights
    }

    /// Effective sample size of the last `tell`, `1 / Σ w²` (1: one candidate decides; N: all alike).
    pub fn effective_samples(&self) -> f32 {
        let s: f32 = self.weights.iter().map(|w| w * w).sum();
        if s > 0.0 {
            1.0 / s
        } else {
            0.0
        }
    }

    /// The candidates of the pending `ask`, if any.
    pub fn pending(&self) -> Option<&Candidates> {
        self.pending.as_ref()
    }

    /// Samples N candidates around the mean from the gripper's position: `H_t` constrained
    /// actions each, extended by place reaching. An error once the planned steps are over
    /// (then move straight to the place: [`Mppi::straight_step`]).
    pub fn ask(&mut self, gripper: [f32; 3]) -> Result<&Candidates> {
        if self.horizon() == 0 {
            return Err(Error::Protocol("the planned steps are over: move straight to the place"));
        }
        let sigma = self.config.sigma(self.geometry.action_norm);
        let candidates = sample_candidates(
            &mut self.rng,
            &self.mean,
            self.config.candidates,
            sigma,
            &self.geometry,
            gripper,
            self.config.reach_tolerance,
            self.config.max_tries,
        );
        Ok(self.pending.insert(candidates))
    }

    /// Updates the mean from the costs of the pending candidates (N values of J) and returns
    /// the action to execute, `a*_t`. The un-executed tail becomes the next mean.
    pub fn tell(&mut self, costs: &[f32]) -> Result<[f32; 3]> {
        self.update(costs)?;
        let action = self.plan[0];
        self.t += 1;
        let mut mean: Vec<[f32; 3]> = self.plan[1..].to_vec();
        let next = self.horizon();
        mean.truncate(next);
        while mean.len() < next {
            mean.push(self.init_plan[self.t + mean.len()]);
        }
        self.mean = mean;
        Ok(action)
    }

    /// The update of Eq. (3) without executing: the mean becomes the updated plan and t stays.
    /// Calling `ask`/`update` repeatedly runs several MPPI iterations in one control step.
    pub fn update(&mut self, costs: &[f32]) -> Result<&[[f32; 3]]> {
        let candidates = self.pending.take().ok_or(Error::Protocol("tell() needs a pending ask()"))?;
        if costs.len() != candidates.count {
            let err = Error::shape("costs", format!("{} (one per candidate)", candidates.count), costs.len());
            self.pending = Some(candidates);
            return Err(err);
        }
        let weights = mppi_weights(costs, self.config.temperature);
        let best = (0..costs.len()).max_by(|&a, &b| weights[a].total_cmp(&weights[b])).unwrap_or(0);
        let v = self.geometry.action_norm;
        let plan: Vec<[f32; 3]> = (0..candidates.horizon)
            .map(|h| {
                let mut u = [0.0f64; 3];
                for (n, w) in weights.iter().enumerate() {
                    let a = candidates.sampled_of(n)[h];
                    for k in 0..3 {
                        u[k] += *w as f64 * a[k] as f64;
                    }
                }
                let u = [u[0] as f32, u[1] as f32, u[2] as f32];
                let n = norm(u);
                // A weighted mean of steps of norm v is shorter than v: the paper's actions have norm v.
                if n > 1e-6 * v {
                    scale(u, v / n)
                } else {
                    candidates.sampled_of(best)[h]
                }
            })
            .collect();
        self.mean = plan.clone();
        self.plan = plan;
        self.weights = weights;
        Ok(&self.plan)
    }

    /// Open loop: the next action of the current mean without re-planning (t advances, the mean
    /// shifts). `None` once the plan is used up.
    pub fn advance(&mut self) -> Option<[f32; 3]> {
        if self.mean.is_empty() || self.horizon() == 0 {
            return None;
        }
        let a = self.mean.remove(0);
        self.t += 1;
        self.mean.truncate(self.horizon());
        Some(a)
    }

    /// A straight-line step of at most v from `gripper` towards the place.
    pub fn straight_step(&self, gripper: [f32; 3]) -> [f32; 3] {
        straight_step(gripper, self.geometry.aim, self.geometry.action_norm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use halffold_env::math::{distance, dot, sub};
    use halffold_env::Bounds;

    fn geometry() -> FoldGeometry {
        FoldGeometry::default_square()
    }

    #[test]
    fn weights_sum_to_one_and_survive_huge_costs() {
        for costs in [vec![1e6f32, 0.0, 1e6], vec![1e6, 1e6 + 0.01, 2e6], vec![-1e6, 3.0, 1e6], vec![0.5; 7]] {
            for lambda in [0.01f32, 1.0, 1e-6] {
                let w = mppi_weights(&costs, lambda);
                let s: f32 = w.iter().sum();
                assert!((s - 1.0).abs() < 1e-5, "{costs:?} {lambda}: {w:?}");
                assert!(w.iter().all(|x| x.is_finite() && *x >= 0.0));
            }
        }
        let w = mppi_weights(&[1e6, 0.0, 1e6], 0.01);
        assert_eq!(w, vec![0.0, 1.0, 0.0]);
        let w = mppi_weights(&[0.0, 0.01], 0.01);
        assert!((w[1] / w[0] - (-1.0f32).exp()).abs() < 1e-6);
        let w = mppi_weights(&[f32::NAN, 1.0, f32::INFINITY], 0.01);
        assert_eq!(w, vec![0.0, 1.0, 0.0]);
        assert_eq!(mppi_weights(&[f32::NAN, f32::NAN], 0.01), vec![0.5, 0.5]);
    }

    #[test]
    fn sampled_actions_have_norm_v_and_nonnegative_cosine_and_candidates_reach_the_place() {
        let g = geometry();
        for init in [MeanInit::Zero, MeanInit::Random, MeanInit::Triangular] {
            let config = MppiConfig { init, covariance: 0.11, ..MppiConfig::default() };
            let mut mppi = Mppi::new(config, g, 1).unwrap();
            let mut gripper = g.start;
            for _ in 0..config.planned_steps {
                let c = mppi.ask(gripper).unwrap().clone();
                assert_eq!(c.count, 100);
                assert_eq!(c.horizon, mppi.horizon());
                for n in 0..c.count {
                    for a in c.sampled_of(n) {
                        assert!((norm(*a) - 0.03).abs() < 1e-6, "{}", norm(*a));
                        assert!(dot(*a, g.direction) >= 0.0);
                    }
                    let path = c.path_of(n);
                    assert!(distance(*path.last().unwrap(), g.aim) <= 0.024 + 1e-6);
                    // Paths follow the actions from the start.
                    let mut p = c.start;
                    for (a, q) in c.actions_of(n).iter().zip(path) {
                        p = add(p, *a);
                        assert!(distance(p, *q) < 1e-5);
                        assert!(g.bounds.contains(*q));
                    }
                }
                let costs: Vec<f32> = (0..c.count).map(|n| c.lengths[n] as f32 * 0.01).collect();
                let a = mppi.tell(&costs).unwrap();
                assert!((norm(a) - 0.03).abs() < 1e-5);
                assert!(dot(a, g.direction) >= -1e-7);
                gripper = add(gripper, a);
            }
            assert_eq!(mppi.horizon(), 0);
            assert!(mppi.ask(gripper).is_err());
        }
    }

    #[test]
    fn warm_start_shifts_the_plan_by_one_step() {
        let g = geometry();
        for horizon in [12, 5] {
            let config = MppiConfig { horizon, ..MppiConfig::default() };
            let mut mppi = Mppi::new(config, g, 4).unwrap();
            let c = mppi.ask(g.start).unwrap().clone();
            let costs: Vec<f32> = (0..c.count).map(|n| -c.sampled_of(n)[0][0]).collect();
            let a = mppi.tell(&costs).unwrap();
            let plan = mppi.plan().to_vec();
            assert_eq!(plan.len(), horizon);
            assert_eq!(plan[0], a);
            assert_eq!(&mppi.mean()[..horizon - 1], &plan[1..]);
            assert_eq!(mppi.mean().len(), horizon.min(11));
            if horizon == 5 {
                // The new last step is padded from the (zero) initial mean.
                assert_eq!(mppi.mean()[4], [0.0; 3]);
            }
        }
    }

    #[test]
    fn same_seed_same_plan_other_seed_other_plan() {
        let g = geometry();
        let run = |seed| {
            let mut mppi = Mppi::new(MppiConfig::default(), g, seed).unwrap();
            let mut out = vec![];
            let mut p = g.start;
            for _ in 0..3 {
                let c = mppi.ask(p).unwrap().clone();
                let costs: Vec<f32> = (0..c.count).map(|n| c.path_of(n)[0][0]).collect();
                let a = mppi.tell(&costs).unwrap();
                p = add(p, a);
                out.push((c, mppi.plan().to_vec()));
            }
            out
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
    }

    #[test]
    fn quadratic_cost_converges_to_its_minimum() {
        // J = Σ_h |a_h − a*_h|² / v² with a different admissible target a*_h per step.
        let g = FoldGeometry::new([0.0, 0.0, 0.0], [0.0, -10.0, 0.0], [1.0, -5.0], 0.03, Bounds::UNBOUNDED);
        let targets: Vec<[f32; 3]> = (0..12)
            .map(|h| {
                let t = h as f32 / 11.0;
                let d = [0.8 - 1.2 * t, -0.5, 0.6 - t];
                scale(d, 0.03 / norm(d))
            })
            .collect();
        let cost = |a: &[[f32; 3]]| -> f32 {
            a.iter().zip(&targets).map(|(a, t)| norm(sub(*a, *t)).powi(2) / 0.03f32.powi(2)).sum()
        };
        let run = |covariance: f32| {
            let mut mppi = Mppi::new(MppiConfig { covariance, ..MppiConfig::default() }, g, 11).unwrap();
            let mut history = vec![];
            for _ in 0..60 {
                let c = mppi.ask(g.start).unwrap();
                let costs: Vec<f32> = (0..c.count).map(|n| cost(c.sampled_of(n))).collect();
                let plan = mppi.update(&costs).unwrap().to_vec();
                history.push(cost(&plan));
            }
            // Then executing shifts the converged plan.
            let c = mppi.ask(g.start).unwrap();
            let costs: Vec<f32> = (0..c.count).map(|n| cost(c.sampled_of(n))).collect();
            let a = mppi.tell(&costs).unwrap();
            (history, norm(sub(a, targets[0])) / 0.03)
        };
        let (history, first_error) = run(MppiConfig::default().covariance);
        let last = *history.last().unwrap();
        assert!(last < 0.15, "J went {history:?}");
        assert!(history[0] > 10.0 * last);
        assert!(first_error < 0.15, "{first_error}");
        // The reference code's noise (σ = 0.01 m = v/3) cannot concentrate as far with λ = 0.01:
        // each update jumps to about the best sample, whose distance to the optimum is set by σ.
        let (reference, _) = run((0.01f32 / 0.03).powi(2));
        let tail = |h: &[f32]| h[40..].iter().sum::<f32>() / 20.0;
        assert!(tail(&reference) > 3.0 * tail(&history), "{} vs {}", tail(&reference), tail(&history));
    }

    #[test]
    fn open_loop_executes_the_plan_then_stops() {
        let g = geometry();
        let mut mppi = Mppi::new(MppiConfig { open_loop: true, ..MppiConfig::default() }, g, 2).unwrap();
        let c = mppi.ask(g.start).unwrap().clone();
        let costs = vec![0.0; c.count];
        let first = mppi.tell(&costs).unwrap();
        let plan = mppi.plan().to_vec();
        assert_eq!(first, plan[0]);
        let rest: Vec<_> = std::iter::from_fn(|| mppi.advance()).collect();
        assert_eq!(rest, plan[1..].to_vec());
        assert_eq!(mppi.horizon(), 0);
    }

    #[test]
    fn tell_without_ask_and_wrong_cost_counts_are_errors() {
        let mut mppi = Mppi::new(MppiConfig::default(), geometry(), 0).unwrap();
        assert!(matches!(mppi.tell(&[0.0]), Err(Error::Protocol(_))));
        mppi.ask(geometry().start).unwrap();
        assert!(matches!(mppi.tell(&[0.0; 3]), Err(Error::Shape { .. })));
        assert!(mppi.tell(&[0.0; 100]).is_ok());
        assert!(Mppi::new(MppiConfig { temperature: 0.0, ..MppiConfig::default() }, geometry(), 0).is_err());
    }

    #[test]
    fn settings_parse_with_errors_naming_the_field_and_its_range() {
        let field_of = |json: &str| match MppiConfig::from_json(json).and_then(|c| c.validate()) {
            Err(Error::InvalidConfig { field, reason }) => (field, reason),
            other => panic!("{json}: {other:?}"),
        };
        let (field, reason) = field_of(r#"{"candidates": -3}"#);
        assert_eq!((field.as_str(), reason.as_str()), ("candidates", "must be an integer >= 1, got -3"));
        assert_eq!(field_of(r#"{"candidates": 0}"#).1, "must be an integer >= 1, got 0");
        assert_eq!(field_of(r#"{"horizon": 2.5}"#).0, "horizon");
        assert_eq!(field_of(r#"{"planned_steps": 1001}"#).1, "must be an integer in [0, 1000], got 1001");
        assert_eq!(field_of(r#"{"temperature": "hot"}"#).0, "temperature");
        assert_eq!(field_of(r#"{"temperature": "NaN"}"#).1, "must be a finite number");
        assert_eq!(field_of(r#"{"cost": {"w1": "x"}}"#).0, "cost.w1");
        assert_eq!(field_of(r#"{"init": "nope"}"#).0, "init");
        assert!(field_of(r#"{"candidatez": 3}"#).1.contains("candidatez"));
        assert_eq!(field_of("{oops").0, "config");
        let config = MppiConfig::from_json(r#"{"candidates": 8, "cost": {"w2": 0.3}}"#).unwrap();
        assert_eq!((config.candidates, config.horizon, config.cost.w2), (8, 12, 0.3));
        assert!(CostConfig::from_json(r#"{"beta": []}"#).unwrap_err().to_string().contains("cost.beta"));
    }
}
