//! The paper's cost (Eq. 3's J), for one trajectory and batched over N candidates.
//!
//! `J = w1·c1 + w2·c2` with
//! - `c1 = −Σ_{j=1..H_t} β^(H_t − j) · IoU(P̂^U_{t+j}, P^B)`: the IoU after each sampled action,
//!   the last term (j = H_t, weight 1) being the state after place reaching, i.e. the end of the
//!   candidate; intermediate place-reaching states weigh 0;
//! - `c2` = the number of actions after which the gripper's xy lies outside the convex hull of
//!   the t = 0 cloth grown by `hull_margin` (1 mm: the Triangular path runs along the hull's edge).
//!
//! The bottom half is the frozen t = 0 reference (the paper assumes it does not move).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use halffold_env::{fold_iou, ConvexHull, FOLD_IOU_CELL};

use crate::error::{Error, Result};

/// Weights of the cost (paper defaults).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CostConfig {
    /// w1, weight of the alignment term c1 (default 1).
    pub w1: f32,
    /// w2, weight of the hull term c2, per action outside the hull (default 0.03).
    pub w2: f32,
    /// β in (0, 1], discount of earlier alignments (default 0.5).
    pub beta: f32,
    /// Growth of the hull for c2, in metres (default 0.001).
    pub hull_margin: f32,
    /// Cell of the occupancy IoU, in metres (default [`FOLD_IOU_CELL`], 0.01).
    pub cell: f32,
}

impl Default for CostConfig {
    fn default() -> Self {
        Self { w1: 1.0, w2: 0.03, beta: 0.5, hull_margin: 0.001, cell: FOLD_IOU_CELL }
    }
}

impl CostConfig {
    /// Parses weights from JSON (missing fields take the defaults), errors naming the field as
    /// `cost.<field>`. Not validated (see [`CostConfig::validate`]).
    pub fn from_json(json: &str) -> Result<Self> {
        let value: serde_json::Value =
            serde_json::from_str(json).map_err(|e| Error::config("cost", format!("is not valid JSON: {e}")))?;
        crate::error::parse(value, "cost.")
    }

    /// Checks the weights.
    pub fn validate(&self) -> Result<()> {
        let finite = |f: &'static str, v: f32| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(Error::config(f, format!("must be finite and >= 0, got {v}")))
            }
        };
        finite("cost.w1", self.w1)?;
        finite("cost.w2", self.w2)?;
        finite("cost.hull_margin", self.hull_margin)?;
        if !(self.beta >= 0.0 && self.beta <= 1.0) {
            return Err(Error::config("cost.beta", format!("must be in [0, 1], got {}", self.beta)));
        }
        if !(self.cell > 0.0 && self.cell.is_finite()) {
            return Err(Error::config("cost.cell", format!("must be > 0, got {}", self.cell)));
        }
        Ok(())
    }

    /// Weight of the IoU after action `k` (0-based) in c1, for a candidate of `len` actions
    /// whose first `horizon` are sampled: `β^(H_t − (k+1))` for the sampled actions before the
    /// last, 1 for the candidate's last action, 0 for the place-reaching steps in between.
    pub fn iou_weight(&self, horizon: usize, len: usize, k: usize) -> f32 {
        if k + 1 == len {
            1.0
        } else if k + 1 < horizon {
            self.beta.powi((horizon - (k + 1)) as i32)
        } else {
            0.0
        }
    }

    /// J for one trajectory: `ious[k]` is the IoU after action k (the last one the final IoU),
    /// `exits` the number of actions that ended outside the hull.
    pub fn trajectory_cost(&self, horizon: usize, ious: &[f32], exits: usize) -> f32 {
        let len = ious.len();
        let c1: f32 = ious.iter().enumerate().map(|(k, iou)| self.iou_weight(horizon, len, k) * iou).sum();
        -self.w1 * c1 + self.w2 * exits as f32
    }

    /// c2: how many of `path`'s positions lie outside `hull` grown by `hull_margin`.
    pub fn hull_exits(&self, hull: &ConvexHull, path: &[[f32; 3]]) -> usize {
        path.iter().filter(|p| !hull.contains([p[0], p[1]], self.hull_margin)).count()
    }
}

/// The inputs of [`batch_cost`]: N candidates of at most L steps, each step's predicted upper
/// half holding P points. Layouts are row-major: `paths` N x L, `upper` N x L x P.
#[derive(Clone, Copy, Debug)]
pub struct CostInputs<'a> {
    /// `H_t`, the sampled actions at the front of every candidate.
    pub horizon: usize,
    /// Length of each candidate (N values, each in 1..=L).
    pub lengths: &'a [usize],
    /// L, the padded length.
    pub max_len: usize,
    /// Gripper position after each action (N x L).
    pub paths: &'a [[f32; 3]],
    /// Predicted upper-half points after each action (N x L x P).
    pub upper: &'a [[f32; 3]],
    /// P, points per predicted cloud.
    pub points: usize,
    /// The bottom half (its frozen t = 0 reference).
    pub bottom: &'a [[f32; 3]],
    /// Convex hull of the t = 0 cloth.
    pub hull: &'a ConvexHull,
}

/// The paper's cost of N candidates from predicted clouds: N values of J. IoUs are computed in
/// parallel (rayon), only for the steps c1 weighs.
pub fn batch_cost(config: &CostConfig, inputs: &CostInputs<'_>) -> Result<Vec<f32>> {
    let n = inputs.lengths.len();
    let (l, p) = (inputs.max_len, inputs.points);
    if inputs.paths.len() != n * l {
        return Err(Error::shape("paths", format!("{} x {l}", n), inputs.paths.len()));
    }
    if inputs.upper.len() != n * l * p {
        return Err(Error::shape("upper", format!("{n} x {l} x {p}"), inputs.upper.len()));
    }
    if let Some(bad) = inputs.lengths.iter().find(|&&len| len == 0 || len > l) {
        return Err(Error::config("lengths", format!("each must be in [1, {l}], got {bad}")));
    }
    let costs = (0..n)
        .into_par_iter()
        .map(|c| {
            let len = inputs.lengths[c];
            let mut c1 = 0.0f32;
            for k in 0..len {
                let w = config.iou_weight(inputs.horizon, len, k);
                if w == 0.0 {
                    continue;
                }
                let start = (c * l + k) * p;
                c1 += w * fold_iou(&inputs.upper[start..start + p], inputs.bottom, config.cell);
            }
            let exits = config.hull_exits(inputs.hull, &inputs.paths[c * l..c * l + len]);
            -config.w1 * c1 + config.w2 * exits as f32
        })
        .collect();
    Ok(costs)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square_hull() -> ConvexHull {
        ConvexHull { vertices: vec![[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]] }
    }

    #[test]
    fn weights_discount_early_steps_and_count_the_end_fully() {
        let c = CostConfig::default();
        // H_t = 3 sampled actions then 2 place-reaching steps.
        let w: Vec<f32> = (0..5).map(|k| c.iou_weight(3, 5, k)).collect();
        assert_eq!(w, vec![0.25, 0.5, 0.0, 0.0, 1.0]);
        // Without place reaching the H_t-th state is the end.
        let w: Vec<f32> = (0..3).map(|k| c.iou_weight(3, 3, k)).collect();
        assert_eq!(w, vec![0.25, 0.5, 1.0]);
        assert!((c.trajectory_cost(3, &[0.4, 0.4, 0.8], 2) - (-(0.1 + 0.2 + 0.8) + 0.06)).abs() < 1e-6);
    }

    #[test]
    fn batch_cost_matches_the_per_trajectory_cost() {
        let c = CostConfig::default();
        let hull = square_hull();
        let bottom: Vec<[f32; 3]> =
            (0..25).map(|i| [-0.1 + 0.05 * (i % 5) as f32, -0.1 + 0.025 * (i / 5) as f32, 0.0]).collect();
        let (n, l, p) = (3usize, 4usize, 25usize);
        let mut upper = vec![[0.0f32; 3]; n * l * p];
        for (i, q) in upper.iter_mut().enumerate() {
            let shift = 0.01 * ((i / p) % 7) as f32;
            let b = bottom[i % p];
            *q = [b[0] + shift, b[1] + shift, 0.01];
        }
        let lengths = vec![4, 2, 3];
        let mut paths = vec![[0.0f32, 0.0, 0.05]; n * l];
        paths[1] = [0.3, 0.0, 0.05]; // candidate 0, action 1 leaves the hull
        let inputs = CostInputs {
            horizon: 2,
            lengths: &lengths,
            max_len: l,
            paths: &paths,
            upper: &upper,
            points: p,
            bottom: &bottom,
            hull: &hull,
        };
        let costs = batch_cost(&c, &inputs).unwrap();
        for (cand, len) in lengths.iter().enumerate() {
            let ious: Vec<f32> = (0..*len)
                .map(|k| fold_iou(&upper[(cand * l + k) * p..(cand * l + k + 1) * p], &bottom, c.cell))
                .collect();
            let exits = c.hull_exits(&hull, &paths[cand * l..cand * l + len]);
            assert!((costs[cand] - c.trajectory_cost(2, &ious, exits)).abs() < 1e-6);
        }
        assert!(
            costs[0]
                > c.trajectory_cost(
                    2,
                    &[fold_iou(&upper[0..p], &bottom, 0.01), 0.0, 0.0, fold_iou(&upper[3 * p..4 * p], &bottom, 0.01)],
                    0
                )
        );
        let bad = CostInputs { points: 24, ..inputs };
        assert!(batch_cost(&c, &bad).is_err());
    }
}
