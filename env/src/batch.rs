//! Many environments stepped together, one per thread-pool task (rayon).

use rayon::prelude::*;

use crate::error::Result;
use crate::task::{HalfFold, ResetOptions, StepOutcome};

/// A batch of independent environments of one config. Stepping spreads the environments over
/// rayon's pool; each environment's result does not depend on the pool's size or schedule.
#[derive(Clone)]
pub struct Batch {
    envs: Vec<HalfFold>,
}

impl Batch {
    /// A batch of `n` copies of `env`.
    pub fn new(env: HalfFold, n: usize) -> Self {
        Self { envs: vec![env; n] }
    }

    /// The environments.
    pub fn envs(&self) -> &[HalfFold] {
        &self.envs
    }

    /// The environments, mutably.
    pub fn envs_mut(&mut self) -> &mut [HalfFold] {
        &mut self.envs
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Whether the batch is empty.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// Resets every environment (env i with `seeds[i]`).
    pub fn reset(&mut self, seeds: &[Option<u64>], options: &ResetOptions) -> Result<()> {
        self.envs.par_iter_mut().zip(seeds).try_for_each(|(env, seed)| env.reset(*seed, options))
    }

    /// Steps every environment with its action, in parallel.
    pub fn step(&mut self, actions: &[[f32; 3]]) -> Vec<Result<StepOutcome>> {
        self.envs.par_iter_mut().zip(actions).map(|(env, a)| env.step(*a)).collect()
    }
}
