//! What every folding agent of the project shares: the [`Policy`] trait and the episode loop.

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::task::{HalfFold, ResetOptions};

/// Anything that folds: called once per episode with the freshly reset environment, then once
/// per action. Policies read the true state from `env` (scripted ones only its gripper and
/// geometry; the oracle its whole state).
pub trait Policy {
    /// Starts an episode; `env` has just been reset.
    fn reset(&mut self, env: &HalfFold);
    /// The next gripper displacement (metres).
    fn act(&mut self, env: &HalfFold) -> [f32; 3];
    /// A short name for tables.
    fn name(&self) -> String;
}

/// One folded episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// The final fold IoU.
    pub final_iou: f32,
    /// The actions taken (metres).
    pub actions: Vec<[f32; 3]>,
    /// Gripper positions: at t = 0, then after each action.
    pub grippers: Vec<[f32; 3]>,
    /// Fold IoU after each action (the last one is the final IoU).
    pub ious: Vec<f32>,
    /// Actions whose gripper ended outside the flat cloth's hull (grown by 1 mm).
    pub hull_exits: usize,
}

/// Resets `env` with `seed` and `options`, lets `policy` fold it, and scores the fold.
pub fn run_episode(
    env: &mut HalfFold,
    policy: &mut dyn Policy,
    seed: Option<u64>,
    options: &ResetOptions,
) -> Result<Episode> {
    env.reset(seed, options)?;
    policy.reset(env);
    let mut episode =
        Episode { final_iou: 0.0, actions: vec![], grippers: vec![env.gripper()], ious: vec![], hull_exits: 0 };
    while !env.is_done() {
        let action = policy.act(env);
        let outcome = env.step(action)?;
        episode.actions.push(action);
        episode.grippers.push(env.gripper());
        episode.ious.push(outcome.final_iou.unwrap_or(outcome.iou));
        episode.hull_exits += outcome.hull_exit as usize;
    }
    episode.final_iou = env.final_iou().unwrap_or(0.0);
    Ok(episode)
}
