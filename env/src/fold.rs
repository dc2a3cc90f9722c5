//! The geometry of a fold as planners and scripted paths see it: where it starts and ends, the
//! gripper's box, and the step primitives they share (the straight-line "place reaching" and the
//! paper's constrained random step).
//!
//! Nothing here moves the simulator: positions and displacements are in metres.

use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::math::{add, cosine, distance, lerp, norm, scale, sub};
use crate::task::HalfFold;

/// Place reaching stops once the gripper is this close to the place aim, in metres (the
/// reference code's `0.8 · v`).
pub const REACH_TOLERANCE: f32 = 0.024;

/// An axis-aligned box the gripper stays in (metres).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    /// Lower corner.
    pub lo: [f32; 3],
    /// Upper corner.
    pub hi: [f32; 3],
}

impl Bounds {
    /// No bounds.
    pub const UNBOUNDED: Bounds = Bounds { lo: [f32::NEG_INFINITY; 3], hi: [f32::INFINITY; 3] };

    /// Whether `p` lies inside (edges included).
    pub fn contains(&self, p: [f32; 3]) -> bool {
        (0..3).all(|k| self.lo[k] <= p[k] && p[k] <= self.hi[k])
    }

    /// `p` clamped into the box.
    pub fn clamp(&self, p: [f32; 3]) -> [f32; 3] {
        [p[0].clamp(self.lo[0], self.hi[0]), p[1].clamp(self.lo[1], self.hi[1]), p[2].clamp(self.lo[2], self.hi[2])]
    }
}

/// Where a fold starts and ends, as the planners and the scripted paths see it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FoldGeometry {
    /// Gripper position at t = 0, after the lift (metres).
    pub start: [f32; 3],
    /// The place target as the environment scores it (the t = 0 position of the place corner).
    pub place: [f32; 3],
    /// What paths aim at: the place's xy at the lowest gripper height the environment allows.
    pub aim: [f32; 3],
    /// Unit pick → place direction in the table plane at t = 0 (`d_pp`; z = 0).
    pub direction: [f32; 3],
    /// Unit vector in the table plane, perpendicular to `direction`, pointing towards the cloth's
    /// centre (the side the reference code's 3-D shapes bulge to for a positive offset).
    pub lateral: [f32; 3],
    /// Action norm `v` in metres.
    pub action_norm: f32,
    /// The gripper's workspace (the environment's box, floor at its lowest gripper height).
    pub bounds: Bounds,
}

impl FoldGeometry {
    /// The geometry of `env`'s current episode, read at t = 0 (call right after `reset`).
    pub fn of(env: &HalfFold) -> Self {
        let task = &env.config().task;
        let mut lo = [task.workspace[0][0], task.workspace[1][0], task.workspace[2][0]];
        let hi = [task.workspace[0][1], task.workspace[1][1], task.workspace[2][1]];
        lo[2] = lo[2].max(task.min_gripper_z);
        let hull = &env.hull().vertices;
        let centre = if hull.is_empty() {
            [0.0, 0.0]
        } else {
            let s = hull.iter().fold([0.0f32; 2], |a, v| [a[0] + v[0], a[1] + v[1]]);
            [s[0] / hull.len() as f32, s[1] / hull.len() as f32]
        };
        Self::new(env.gripper(), env.place(), centre, task.action_norm, Bounds { lo, hi })
    }

    /// The default square's geometry at t = 0 (corner lifted 1 cm, the default workspace),
    /// without building an environment: for tests and examples.
    pub fn default_square() -> Self {
        let bounds = Bounds { lo: [-0.3, -0.3, 0.01], hi: [0.3, 0.3, 0.3] };
        Self::new([-0.1, 0.1, 0.0137], [-0.1, -0.1, 0.0037], [0.0, 0.0], 0.03, bounds)
    }

    /// A geometry from its parts; `centre` is the cloth's centre in the table plane.
    pub fn new(start: [f32; 3], place: [f32; 3], centre: [f32; 2], action_norm: f32, bounds: Bounds) -> Self {
        let aim = [place[0], place[1], place[2].max(bounds.lo[2])];
        let d = [place[0] - start[0], place[1] - start[1], 0.0];
        let n = norm(d);
        let direction = if n > 0.0 { scale(d, 1.0 / n) } else { [0.0, -1.0, 0.0] };
        let mut lateral = [-direction[1], direction[0], 0.0];
        let mid = lerp(start, place, 0.5);
        let to_centre = [centre[0] - mid[0], centre[1] - mid[1], 0.0];
        if crate::math::dot(lateral, to_centre) < 0.0 {
            lateral = scale(lateral, -1.0);
        }
        Self { start, place, aim, direction, lateral, action_norm, bounds }
    }
}

/// The displacements that follow `path` from `start`.
pub fn actions_along(start: [f32; 3], path: &[[f32; 3]]) -> Vec<[f32; 3]> {
    let mut prev = start;
    path.iter()
        .map(|p| {
            let a = sub(*p, prev);
            prev = *p;
            a
        })
        .collect()
}

/// One straight-line step of at most `v` from `from` towards `aim`.
pub fn straight_step(from: [f32; 3], aim: [f32; 3], v: f32) -> [f32; 3] {
    let d = sub(aim, from);
    let n = norm(d);
    if n <= v {
        d
    } else {
        scale(d, v / n)
    }
}

/// Place reaching: the straight-line steps of at most `v` that take `from` to within
/// `tolerance` of `aim` (none if it is already there). The positions after each step.
pub fn place_reaching(from: [f32; 3], aim: [f32; 3], v: f32, tolerance: f32) -> Vec<[f32; 3]> {
    let mut out = Vec::new();
    let mut p = from;
    // Each step gains v (or lands on aim), so this ends; the cap guards against NaN input.
    while distance(p, aim) > tolerance && out.len() < 10_000 {
        p = add(p, straight_step(p, aim, v));
        out.push(p);
    }
    out
}

/// The paper's constrained sampling of one action: `mean + ε`, `ε ~ N(0, sigma² I)` (metres),
/// redrawn until `cos(mean + ε, direction) ≥ 0` and `from + a` stays in `bounds`, then scaled to
/// norm `v`. With a zero mean the direction is uniform on the half-sphere facing the place.
/// After `max_tries` rejections it falls back to `v · direction` (clamped into `bounds`).
#[allow(clippy::too_many_arguments)]
pub fn constrained_action<R: Rng + ?Sized>(
    rng: &mut R,
    mean: [f32; 3],
    sigma: f32,
    direction: [f32; 3],
    v: f32,
    from: [f32; 3],
    bounds: &Bounds,
    max_tries: usize,
) -> [f32; 3] {
    for _ in 0..max_tries {
        let e: [f32; 3] = [rng.sample(StandardNormal), rng.sample(StandardNormal), rng.sample(StandardNormal)];
        let d = add(mean, scale(e, sigma));
        let n = norm(d);
        if n.is_nan() || n <= 1e-12 || cosine(d, direction) < 0.0 {
            continue;
        }
        let a = scale(d, v / n);
        if bounds.contains(add(from, a)) {
            return a;
        }
    }
    let target = bounds.clamp(add(from, scale(direction, v)));
    sub(target, from)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::dot;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn geometry_points_at_the_place_and_towards_the_centre() {
        let g = FoldGeometry::default_square();
        assert!((g.direction[1] + 1.0).abs() < 1e-6);
        assert!((g.lateral[0] - 1.0).abs() < 1e-6, "{:?}", g.lateral);
        assert_eq!(g.aim, [-0.1, -0.1, 0.01]);
    }

    #[test]
    fn place_reaching_ends_within_tolerance_in_steps_of_at_most_v() {
        let g = FoldGeometry::default_square();
        for from in [[0.1, 0.2, 0.15], [-0.1, 0.1, 0.0137], [-0.11, -0.09, 0.02], [0.2, -0.25, 0.3]] {
            let path = place_reaching(from, g.aim, 0.03, REACH_TOLERANCE);
            let end = path.last().copied().unwrap_or(from);
            assert!(distance(end, g.aim) <= REACH_TOLERANCE + 1e-6);
            for a in actions_along(from, &path) {
                assert!(norm(a) <= 0.03 + 1e-6);
            }
        }
        assert!(place_reaching(g.aim, g.aim, 0.03, REACH_TOLERANCE).is_empty());
    }

    #[test]
    fn constrained_actions_have_norm_v_nonnegative_cosine_and_stay_in_bounds() {
        let g = FoldGeometry::default_square();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for mean in [[0.0; 3], [0.0, 0.03, 0.0], [0.03, 0.0, -0.01]] {
            for _ in 0..2000 {
                let a = constrained_action(&mut rng, mean, 0.01, g.direction, 0.03, g.start, &g.bounds, 1000);
                assert!((norm(a) - 0.03).abs() < 1e-6, "{}", norm(a));
                assert!(dot(a, g.direction) >= 0.0);
                assert!(g.bounds.contains(add(g.start, a)));
            }
        }
    }
}
