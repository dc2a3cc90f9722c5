//! Many observed environments stepped together, one per thread-pool task (rayon), with
//! Gymnasium's `NEXT_STEP` autoreset.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::observed::{ObservedEnv, StepResult};
use crate::task::ResetOptions;

/// A batch of independent environments of one config. Stepping spreads the environments over
/// rayon's pool; each environment's result does not depend on the pool's size or schedule.
#[derive(Clone)]
pub struct Batch {
    envs: Vec<ObservedEnv>,
}

/// What one [`Batch::step`] reports: per env its result and whether it was reset instead of
/// stepped (autoreset).
#[derive(Clone, Debug)]
pub struct BatchStep {
    /// Env i's observation, reward, terminated flag and info.
    pub results: Vec<StepResult>,
    /// Whether env i ended on the previous call and was reset on this one.
    pub reset: Vec<bool>,
}

impl Batch {
    /// A batch of `n >= 1` copies of `env`. Each copy draws its own seed from entropy at its
    /// first reset without a seed, so a seedless batch holds distinct episodes.
    pub fn new(env: impl Into<ObservedEnv>, n: usize) -> Result<Self> {
        if n == 0 {
            return Err(Error::config("num_envs", "must be at least 1, got 0"));
        }
        Ok(Self { envs: vec![env.into(); n] })
    }

    /// The environments.
    pub fn envs(&self) -> &[ObservedEnv] {
        &self.envs
    }

    /// Env `i`, or a config error naming the index.
    pub fn env(&self, i: usize) -> Result<&ObservedEnv> {
        self.envs.get(i).ok_or_else(|| Error::config("index", format!("must be < num_envs {}, got {i}", self.len())))
    }

    /// Env `i`, mutably.
    pub fn env_mut(&mut self, i: usize) -> Result<&mut ObservedEnv> {
        let n = self.len();
        self.envs.get_mut(i).ok_or_else(|| Error::config("index", format!("must be < num_envs {n}, got {i}")))
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Whether the batch is empty (never: [`Batch::new`] needs one env).
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// Resets every environment, env i with `seeds[i]`.
    pub fn reset(&mut self, seeds: &[Option<u64>], options: &ResetOptions) -> Result<Vec<StepResult>> {
        self.reset_masked(seeds, options, None)
    }

    /// Resets the environments where `mask` is true (all for `None`), env i with `seeds[i]`;
    /// the others report their current observation. Errors name the env.
    pub fn reset_masked(
        &mut self,
        seeds: &[Option<u64>],
        options: &ResetOptions,
        mask: Option<&[bool]>,
    ) -> Result<Vec<StepResult>> {
        let n = self.len();
        if seeds.len() != n {
            return Err(Error::config("seed", format!("expected {n} seeds, got {}", seeds.len())));
        }
        if let Some(m) = mask {
            if m.len() != n {
                return Err(Error::config("options.reset_mask", format!("expected {n} entries, got {}", m.len())));
            }
        }
        let results: Vec<Result<StepResult>> = self
            .envs
            .par_iter_mut()
            .enumerate()
            .map(|(i, env)| if mask.is_none_or(|m| m[i]) { env.reset(seeds[i], options) } else { Ok(env.current(0.0)) })
            .collect();
        collect(results)
    }

    /// Steps env i with `actions[i]` ([-1, 1] units), in parallel. With `autoreset`, an env that
    /// ended on the previous call is reset instead (its seed stream continued, no options) and
    /// reports its reset observation, reward 0 and terminated false; without, stepping an ended
    /// env is an [`Error::EpisodeOver`]. Every action is checked first (once: the envs then step
    /// it unchecked), so a bad one leaves the whole batch untouched.
    pub fn step(&mut self, actions: &[[f32; 3]], autoreset: bool) -> Result<BatchStep> {
        let n = self.len();
        if actions.len() != n {
            return Err(Error::ActionShape {
                what: "actions",
                expected: format!("({n}, 3)"),
                got: format!("({}, 3)", actions.len()),
            });
        }
        let reset: Vec<bool> = self.envs.iter().map(|e| autoreset && e.task().is_done()).collect();
        for (i, (env, a)) in self.envs.iter().zip(actions).enumerate() {
            if !reset[i] {
                env.check_action(*a).map_err(|e| e.in_env(i))?;
            }
        }
        let results: Vec<Result<StepResult>> = self
            .envs
            .par_iter_mut()
            .zip(actions.par_iter())
            .zip(reset.par_iter())
            .map(|((env, a), &r)| if r { env.reset(None, &ResetOptions::default()) } else { env.step_checked(*a) })
            .collect();
        Ok(BatchStep { results: collect(results)?, reset })
    }
}

/// Every env's result, or the first error, naming its env.
fn collect(results: Vec<Result<StepResult>>) -> Result<Vec<StepResult>> {
    results.into_iter().enumerate().map(|(i, r)| r.map_err(|e| e.in_env(i))).collect()
}
