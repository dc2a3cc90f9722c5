//! The paper's constrained sampling and place reaching, over a batch of N candidates.
//!
//! A batch holds, for each candidate n, `H_t` sampled actions followed by the straight-line
//! place-reaching steps, and the gripper position after every action. Candidates have different
//! lengths; the arrays are padded to the longest one (`max_len`): actions with zeros, paths with
//! the candidate's last position, so a model may predict every padded step without special cases.

use rand::Rng;
use serde::{Deserialize, Serialize};

use halffold_env::math::{add, sub};
use halffold_env::{constrained_action, place_reaching, FoldGeometry};

/// N candidate action sequences with their gripper paths (shapes in the symbols of
/// [`crate::MppiConfig`]: N candidates, `L = max_len` steps each).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Candidates {
    /// N.
    pub count: usize,
    /// `H_t`: the sampled (optimised) actions at the front of every candidate.
    pub horizon: usize,
    /// L: the longest candidate (sampled actions plus place reaching).
    pub max_len: usize,
    /// Gripper position the candidates start from (metres).
    pub start: [f32; 3],
    /// Length of each candidate (N), at least `horizon`.
    pub lengths: Vec<usize>,
    /// Actions, N x L, row-major, zero-padded (metres).
    pub actions: Vec<[f32; 3]>,
    /// Gripper position after each action, N x L, padded with the last position (metres).
    pub paths: Vec<[f32; 3]>,
}

impl Candidates {
    /// The actions of candidate `n` (sampled then place reaching), without padding.
    pub fn actions_of(&self, n: usize) -> &[[f32; 3]] {
        &self.actions[n * self.max_len..n * self.max_len + self.lengths[n]]
    }

    /// The gripper path of candidate `n`, without padding.
    pub fn path_of(&self, n: usize) -> &[[f32; 3]] {
        &self.paths[n * self.max_len..n * self.max_len + self.lengths[n]]
    }

    /// The sampled (optimised) actions of candidate `n`: its first `horizon` actions.
    pub fn sampled_of(&self, n: usize) -> &[[f32; 3]] {
        &self.actions[n * self.max_len..n * self.max_len + self.horizon]
    }
}

/// One candidate before packing: its actions and the gripper position after each.
pub type Row = (Vec<[f32; 3]>, Vec<[f32; 3]>);

/// Draws N candidates around `mean` (`H_t` actions, metres) from `start`: each action is
/// `mean_h + ε`, `ε ~ N(0, sigma² I)`, redrawn until its cosine to the pick → place direction
/// is ≥ 0 and the gripper stays in the workspace, then scaled to norm v; each candidate is then
/// extended in a straight line to within `reach_tolerance` of the place.
#[allow(clippy::too_many_arguments)]
pub fn sample_candidates<R: Rng + ?Sized>(
    rng: &mut R,
    mean: &[[f32; 3]],
    count: usize,
    sigma: f32,
    geometry: &FoldGeometry,
    start: [f32; 3],
    reach_tolerance: f32,
    max_tries: usize,
) -> Candidates {
    let horizon = mean.len();
    let v = geometry.action_norm;
    let mut rows: Vec<Row> = Vec::with_capacity(count);
    for _ in 0..count {
        let mut actions = Vec::with_capacity(horizon + 8);
        let mut path = Vec::with_capacity(horizon + 8);
        let mut p = start;
        for m in mean {
            let a = constrained_action(rng, *m, sigma, geometry.direction, v, p, &geometry.bounds, max_tries);
            p = add(p, a);
            actions.push(a);
            path.push(p);
        }
        for q in place_reaching(p, geometry.aim, v, reach_tolerance) {
            actions.push(sub(q, p));
            path.push(q);
            p = q;
        }
        rows.push((actions, path));
    }
    pack(rows, horizon, start)
}

/// Packs per-candidate rows into padded [`Candidates`].
pub fn pack(rows: Vec<Row>, horizon: usize, start: [f32; 3]) -> Candidates {
    let count = rows.len();
    let max_len = rows.iter().map(|r| r.0.len()).max().unwrap_or(0).max(horizon).max(1);
    let mut actions = vec![[0.0; 3]; count * max_len];
    let mut paths = vec![start; count * max_len];
    let mut lengths = Vec::with_capacity(count);
    for (n, (a, p)) in rows.into_iter().enumerate() {
        let len = a.len();
        lengths.push(len);
        actions[n * max_len..n * max_len + len].copy_from_slice(&a);
        paths[n * max_len..n * max_len + len].copy_from_slice(&p);
        let last = p.last().copied().unwrap_or(start);
        for slot in &mut paths[n * max_len + len..(n + 1) * max_len] {
            *slot = last;
        }
    }
    Candidates { count, horizon, max_len, start, lengths, actions, paths }
}
