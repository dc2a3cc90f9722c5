//! The simulator as MPPI's model: every candidate is rolled out on a clone of the true state,
//! in parallel (rayon), up to the state after place reaching; AdaFold-Oracle is MPPI on it.
//!
//! A clone shares the solver (an `Arc`) and copies only the episode state, and each rollout is
//! bit-identical to what moving the real environment with the same actions would give, so
//! costs do not depend on the thread pool's size or schedule. Like AdaFold's learned model, the
//! oracle scores the states the moves leave, the gripper still holding the cloth: the release
//! and settling that end a real episode are not simulated per candidate.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;

use halffold_env::math::distance;
use halffold_env::{straight_step, FoldGeometry, HalfFold, Policy, REACH_TOLERANCE};

use crate::cost::CostConfig;
use crate::error::{Error, Result};
use crate::mppi::{Mppi, MppiConfig};
use crate::sampling::Candidates;

/// What one candidate did on the simulator.
#[derive(Clone, Debug, PartialEq)]
pub struct Rollout {
    /// Fold IoU after each action; the last one is the state after place reaching.
    pub ious: Vec<f32>,
    /// Gripper position after each action.
    pub path: Vec<[f32; 3]>,
    /// The fold IoU after the last action.
    pub final_iou: f32,
}

/// Moves a clone of `env` through `actions`, then (unless the gripper is already there)
/// straight-line steps of at most `v` until it is within [`REACH_TOLERANCE`] of `aim` (place
/// reaching). The rollout stops early where the real episode would end: once the gripper is
/// within the env's place tolerance, or at its step limit.
pub fn rollout(env: &HalfFold, actions: &[[f32; 3]], aim: [f32; 3], v: f32) -> Result<Rollout> {
    Ok(rollout_state(env, actions, aim, v)?.0)
}

/// [`rollout`] and the clone it moved, in the state the rollout left it.
fn rollout_state(env: &HalfFold, actions: &[[f32; 3]], aim: [f32; 3], v: f32) -> Result<(Rollout, HalfFold)> {
    if env.is_done() {
        return Err(Error::Env(halffold_env::Error::EpisodeOver));
    }
    let mut sim = env.clone();
    let max_steps = env.config().task.max_steps;
    let mut out = Rollout {
        ious: Vec::with_capacity(actions.len() + 4),
        path: Vec::with_capacity(actions.len() + 4),
        final_iou: 0.0,
    };
    let mut queued = actions.iter().copied();
    while sim.step_index() < max_steps && !sim.is_placed() {
        let a = match queued.next() {
            Some(a) => a,
            None if distance(sim.gripper(), aim) > REACH_TOLERANCE => straight_step(sim.gripper(), aim, v),
            None => break,
        };
        out.ious.push(sim.advance(a)?);
        out.path.push(sim.gripper());
    }
    out.final_iou = out.ious.last().copied().unwrap_or_else(|| env.iou());
    Ok((out, sim))
}

/// The cost J of every candidate, rolled out on clones of `env` in parallel.
pub fn oracle_costs(
    env: &HalfFold,
    candidates: &Candidates,
    cost: &CostConfig,
    geometry: &FoldGeometry,
) -> Result<Vec<f32>> {
    Ok(oracle_costs_counted(env, candidates, cost, geometry)?.0)
}

/// [`oracle_costs`] and the number of actions simulated (the rollouts' lengths summed).
pub fn oracle_costs_counted(
    env: &HalfFold,
    candidates: &Candidates,
    cost: &CostConfig,
    geometry: &FoldGeometry,
) -> Result<(Vec<f32>, usize)> {
    let scored: Vec<(f32, usize)> = (0..candidates.count)
        .into_par_iter()
        .map(|n| {
            let r = rollout(env, candidates.actions_of(n), geometry.aim, geometry.action_norm)?;
            let exits = cost.hull_exits(env.hull(), &r.path);
            Ok((cost.trajectory_cost(candidates.horizon, &r.ious, exits), r.ious.len()))
        })
        .collect::<Result<_>>()?;
    let simulated = scored.iter().map(|s| s.1).sum();
    Ok((scored.into_iter().map(|s| s.0).collect(), simulated))
}

/// What the simulator says of one candidate: the ranking benchmark's ground truth.
#[derive(Clone, Debug, PartialEq)]
pub struct SimulatedCandidate {
    /// The paper's cost J of the rollout (what the oracle plans with).
    pub cost: f32,
    /// The fold IoU after place reaching.
    pub final_iou: f32,
    /// Every particle's position after place reaching.
    pub positions: Vec<[f32; 3]>,
}

/// Every candidate rolled out on a clone of `env` (in parallel, as [`oracle_costs`] does), with
/// its cost, its final IoU and the cloth it leaves: what a learned model's scores are judged by.
pub fn simulate_candidates(
    env: &HalfFold,
    candidates: &Candidates,
    cost: &CostConfig,
    geometry: &FoldGeometry,
) -> Result<Vec<SimulatedCandidate>> {
    (0..candidates.count)
        .into_par_iter()
        .map(|n| {
            let (r, sim) = rollout_state(env, candidates.actions_of(n), geometry.aim, geometry.action_norm)?;
            let exits = cost.hull_exits(env.hull(), &r.path);
            Ok(SimulatedCandidate {
                cost: cost.trajectory_cost(candidates.horizon, &r.ious, exits),
                final_iou: r.final_iou,
                positions: sim.positions().to_vec(),
            })
        })
        .collect()
}

/// How a simulator used as the planner's model differs from the true one: the ranking
/// benchmark's ceilings. A perfect model of the wrong cloth ranks as the simulator with another
/// stiffness does; a perfect model that sees the state through a noisy sensor, as the simulator
/// started from noisy positions does.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Misspecification {
    /// The elastic stiffness to simulate with (N/m), instead of the true cloth's.
    pub elastic: Option<f32>,
    /// The bending stiffness to simulate with (N/m), instead of the true cloth's.
    pub bending: Option<f32>,
    /// Standard deviation (metres) of the Gaussian noise added to each free particle's start
    /// position, independently (the grasped one moves with the gripper and stays).
    pub noise: f32,
    /// Standard deviation (metres, per axis) of one Gaussian translation of all free particles:
    /// an offset of the whole cloth, which its springs do not feel (unlike `noise`).
    pub shift: f32,
    /// The seed of `noise` and `shift`.
    pub seed: u64,
}

impl Misspecification {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<()> {
        for (field, value) in [("elastic", self.elastic), ("bending", self.bending)] {
            if let Some(v) = value {
                if !(v.is_finite() && v > 0.0) {
                    return Err(Error::config(field, format!("must be a finite stiffness > 0 N/m, got {v}")));
                }
            }
        }
        for (field, value) in [("noise", self.noise), ("shift", self.shift)] {
            if !(value.is_finite() && (0.0..=0.01).contains(&value)) {
                return Err(Error::config(field, format!("must be in [0, 0.01] m, got {value}")));
            }
        }
        Ok(())
    }

    /// A clone of `env` in its current state, misspecified.
    pub fn apply(&self, env: &HalfFold) -> Result<HalfFold> {
        self.validate()?;
        let mut snapshot = env.snapshot();
        if let Some(e) = self.elastic {
            snapshot.cloth.elastic = e;
        }
        if let Some(b) = self.bending {
            snapshot.cloth.bending = b;
        }
        if self.noise > 0.0 || self.shift > 0.0 {
            // The offset's three draws first, then three per free particle: the order is the seed's meaning.
            let normal = |field: &str, std: f32| {
                (std > 0.0)
                    .then(|| Normal::new(0.0f32, std).map_err(|e| Error::config(field, e.to_string())))
                    .transpose()
            };
            let (shift, noise) = (normal("shift", self.shift)?, normal("noise", self.noise)?);
            let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
            let mut draw = |n: Option<Normal<f32>>| n.map_or([0.0; 3], |n| std::array::from_fn(|_| n.sample(&mut rng)));
            let offset = draw(shift);
            let pinned = snapshot.state.pinned.map(|p| p as usize);
            for (i, p) in snapshot.state.positions.iter_mut().enumerate() {
                if Some(i) != pinned {
                    let e = draw(noise);
                    (0..3).for_each(|k| p[k] += offset[k] + e[k]);
                }
            }
        }
        let mut sim = env.clone();
        sim.restore(&snapshot)?;
        Ok(sim)
    }
}

/// AdaFold-Oracle: MPPI whose model is the true simulator, re-planned at every step from the
/// environment's current state (or once, with `open_loop`). Episode k of a seeded agent uses
/// its own stream, so a sequence of episodes is reproducible.
#[derive(Clone, Debug)]
pub struct OracleAgent {
    config: MppiConfig,
    seed: u64,
    episodes: u64,
    mppi: Option<Mppi>,
    simulated: usize,
}

impl OracleAgent {
    /// An oracle agent with the given planner settings.
    pub fn new(config: MppiConfig, seed: u64) -> Result<Self> {
        config.validate()?;
        Ok(Self { config, seed, episodes: 0, mppi: None, simulated: 0 })
    }

    /// Actions simulated by the rollouts this episode.
    pub fn simulated_actions(&self) -> usize {
        self.simulated
    }

    /// The planner of the current episode.
    pub fn mppi(&self) -> Option<&Mppi> {
        self.mppi.as_ref()
    }

    /// Reseeds: the next episode draws from `seed` itself.
    pub fn reseed(&mut self, seed: u64) {
        self.seed = seed;
        self.episodes = 0;
    }

    /// One control step: the action for `env`'s current state.
    pub fn try_act(&mut self, env: &HalfFold) -> Result<[f32; 3]> {
        if self.mppi.is_none() {
            self.reset(env);
        }
        let mppi = self.mppi.as_mut().expect("reset creates the planner");
        let gripper = env.gripper();
        if mppi.horizon() == 0 {
            return Ok(mppi.straight_step(gripper));
        }
        if mppi.config().open_loop && mppi.step_index() > 0 {
            return Ok(mppi.advance().unwrap_or_else(|| mppi.straight_step(gripper)));
        }
        let geometry = *mppi.geometry();
        let cost = mppi.config().cost;
        let (costs, simulated) = {
            let candidates = mppi.ask(gripper)?;
            oracle_costs_counted(env, candidates, &cost, &geometry)?
        };
        self.simulated += simulated;
        mppi.tell(&costs)
    }
}

/// Seed of episode `k` of a stream: a SplitMix64 step, so nearby seeds give unrelated streams.
pub fn episode_seed(seed: u64, k: u64) -> u64 {
    let mut z = seed.wrapping_add(k.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Policy for OracleAgent {
    fn reset(&mut self, env: &HalfFold) {
        let geometry = FoldGeometry::of(env);
        let seed = episode_seed(self.seed, self.episodes);
        self.episodes += 1;
        self.simulated = 0;
        self.mppi = Some(Mppi::validated(self.config, geometry, seed));
    }

    fn act(&mut self, env: &HalfFold) -> [f32; 3] {
        // Candidates are finite and `act` is only called on a running episode, so rollouts
        // cannot fail; if one ever does, fall back to the straight completion.
        match self.try_act(env) {
            Ok(a) => a,
            Err(_) => straight_step(env.gripper(), FoldGeometry::of(env).aim, env.config().task.action_norm),
        }
    }

    fn name(&self) -> String {
        if self.config.open_loop {
            "adafold-oracle-ol".into()
        } else {
            "adafold-oracle".into()
        }
    }
}
