//! Pure path generators: the fixed shapes of the AdaFold paper and its reference code, the
//! constrained random step of its sampler, and the straight-line "place reaching" completion.
//!
//! Nothing here touches the simulator: a path is a list of gripper positions (metres), one per
//! action, starting *after* the first action (the start itself is not repeated). Every step of a
//! generated path is at most `v` long ([`Split::AtMostV`]) unless the reference split is asked for.

use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use halffold_env::HalfFold;

/// Reference code's default apex height of the triangular path, in metres.
pub const TRIANGULAR_HEIGHT: f32 = 0.08;

/// Place reaching stops once the gripper is this close to the place aim, in metres (the
/// reference code's `0.8 · v`).
pub const REACH_TOLERANCE: f32 = 0.024;

/// Small vector helpers on `[f32; 3]`.
pub mod geometry {
    /// a + b
    #[inline]
    pub fn add(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
        [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
    }
    /// a - b
    #[inline]
    pub fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
    }
    /// s · a
    #[inline]
    pub fn scale(a: [f32; 3], s: f32) -> [f32; 3] {
        [a[0] * s, a[1] * s, a[2] * s]
    }
    /// a · b
    #[inline]
    pub fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }
    /// |a|
    #[inline]
    pub fn norm(a: [f32; 3]) -> f32 {
        dot(a, a).sqrt()
    }
    /// |a - b|
    #[inline]
    pub fn distance(a: [f32; 3], b: [f32; 3]) -> f32 {
        norm(sub(a, b))
    }
    /// a + t (b - a)
    #[inline]
    pub fn lerp(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
        [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t]
    }
    /// Cosine of the angle between a and b (0 if either is zero).
    #[inline]
    pub fn cosine(a: [f32; 3], b: [f32; 3]) -> f32 {
        let n = norm(a) * norm(b);
        if n > 0.0 {
            dot(a, b) / n
        } else {
            0.0
        }
    }
}

use geometry::{add, cosine, distance, lerp, norm, scale, sub};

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
        if geometry::dot(lateral, to_centre) < 0.0 {
            lateral = scale(lateral, -1.0);
        }
        Self { start, place, aim, direction, lateral, action_norm, bounds }
    }
}

/// How a leg between two waypoints is cut into steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Split {
    /// `ceil(len / v)` equal steps: every step is at most `v` (default).
    #[default]
    AtMostV,
    /// The reference code's `max(1, int(len / v))` equal steps: steps slightly longer than `v`
    /// (the environment then caps them at `v`).
    Reference,
}

/// A fixed folding path, parametrised as in the reference code's grid search
/// (`Adafold/trajectory/grid_search.py`). Heights are absolute gripper heights in metres;
/// `alpha` places the two apexes at `alpha·pick + (1 − alpha)·place` and the reverse.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Shape {
    /// Straight to the place along the table, at the lift height.
    Straight,
    /// The reference's `linear`: straight up to `height`, across at `height`, down to the place.
    Linear {
        /// Traverse height (m).
        height: f32,
    },
    /// The paper's Triangular: one apex at the xy midpoint of pick and place at `height`.
    Triangular {
        /// Apex height (m); the paper uses 0.08.
        height: f32,
    },
    /// The reference's `trapezoidal`: two apexes at `height`, at fractions `alpha` and `1 − alpha`.
    Trapezoid {
        /// Apex height (m).
        height: f32,
        /// Apex position along pick → place, in (0.5, 1]: 1 lifts vertically (as `Linear`).
        alpha: f32,
    },
    /// The reference's `3d`: a trapezoid whose apexes are shifted sideways by `offset` metres
    /// (towards the cloth's centre for a positive offset), a 3-D arc over the cloth.
    Arc3d {
        /// Apex height (m).
        height: f32,
        /// Apex position along pick → place.
        alpha: f32,
        /// Sideways shift of both apexes (m), the reference's `beta`.
        offset: f32,
    },
}

impl Shape {
    /// The paper's Triangular baseline (apex 0.08 m).
    pub const TRIANGULAR: Shape = Shape::Triangular { height: TRIANGULAR_HEIGHT };

    /// Waypoints from `g.start` to `g.aim`, both included.
    pub fn waypoints(&self, g: &FoldGeometry) -> Vec<[f32; 3]> {
        let (s, e) = (g.start, g.aim);
        let at = |p: [f32; 3], h: f32| [p[0], p[1], h];
        match *self {
            Shape::Straight => vec![s, e],
            Shape::Linear { height } => vec![s, at(s, height), at(e, height), e],
            Shape::Triangular { height } => vec![s, at(lerp(s, e, 0.5), height), e],
            Shape::Trapezoid { height, alpha } => {
                vec![s, at(lerp(e, s, alpha), height), at(lerp(s, e, alpha), height), e]
            }
            Shape::Arc3d { height, alpha, offset } => {
                let side = scale(g.lateral, offset);
                vec![s, at(add(lerp(e, s, alpha), side), height), at(add(lerp(s, e, alpha), side), height), e]
            }
        }
    }

    /// The gripper positions after each action along this shape (start excluded, aim included).
    pub fn path(&self, g: &FoldGeometry, split: Split) -> Vec<[f32; 3]> {
        interpolate(&self.waypoints(g), g.action_norm, split)
    }

    /// A short name with parameters, e.g. `trapezoid(h=0.06,a=0.8)`.
    pub fn name(&self) -> String {
        match *self {
            Shape::Straight => "straight".into(),
            Shape::Linear { height } => format!("linear(h={height:.2})"),
            Shape::Triangular { height } => format!("triangular(h={height:.2})"),
            Shape::Trapezoid { height, alpha } => format!("trapezoid(h={height:.2},a={alpha:.1})"),
            Shape::Arc3d { height, alpha, offset } => format!("arc3d(h={height:.2},a={alpha:.1},b={offset:.2})"),
        }
    }
}

/// The reference code's grid: apex heights 0.04 … 0.08 m; `linear` x 5, `trapezoidal` over
/// alpha ∈ {0.7, 0.8, 0.9} x 15, `3d` over alpha and offset ∈ {0.03, 0.05, 0.07} x 45; plus the
/// paper's Triangular at the same heights (5) and Straight: 71 shapes.
pub fn reference_grid() -> Vec<Shape> {
    let heights = [0.04, 0.05, 0.06, 0.07, 0.08];
    let alphas = [0.7, 0.8, 0.9];
    let offsets = [0.03, 0.05, 0.07];
    let mut shapes = vec![Shape::Straight];
    shapes.extend(heights.iter().map(|&height| Shape::Triangular { height }));
    shapes.extend(heights.iter().map(|&height| Shape::Linear { height }));
    for &height in &heights {
        shapes.extend(alphas.iter().map(|&alpha| Shape::Trapezoid { height, alpha }));
    }
    for &height in &heights {
        for &alpha in &alphas {
            shapes.extend(offsets.iter().map(|&offset| Shape::Arc3d { height, alpha, offset }));
        }
    }
    shapes
}

/// Cuts the polyline `waypoints` into steps of at most `v` (or the reference split): the points
/// after each step, the first waypoint excluded and the last included. Legs shorter than 1 µm are
/// skipped.
pub fn interpolate(waypoints: &[[f32; 3]], v: f32, split: Split) -> Vec<[f32; 3]> {
    let mut out = Vec::new();
    for leg in waypoints.windows(2) {
        let (a, b) = (leg[0], leg[1]);
        let len = distance(a, b);
        if len < 1e-6 {
            continue;
        }
        let n = match split {
            Split::AtMostV => (len / v).ceil().max(1.0) as usize,
            Split::Reference => ((len / v).floor() as usize).max(1),
        };
        for k in 1..=n {
            out.push(if k == n { b } else { lerp(a, b, k as f32 / n as f32) });
        }
    }
    out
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
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn geometry() -> FoldGeometry {
        FoldGeometry::default_square()
    }

    #[test]
    fn geometry_points_at_the_place_and_towards_the_centre() {
        let g = geometry();
        assert!((g.direction[1] + 1.0).abs() < 1e-6);
        assert!((g.lateral[0] - 1.0).abs() < 1e-6, "{:?}", g.lateral);
        assert_eq!(g.aim, [-0.1, -0.1, 0.01]);
    }

    #[test]
    fn every_shape_steps_at_most_v_and_ends_at_the_aim() {
        let g = geometry();
        for shape in reference_grid() {
            let path = shape.path(&g, Split::AtMostV);
            assert!(!path.is_empty());
            assert_eq!(*path.last().unwrap(), g.aim, "{}", shape.name());
            for a in actions_along(g.start, &path) {
                assert!(norm(a) <= g.action_norm + 1e-7, "{}: step {}", shape.name(), norm(a));
            }
        }
    }

    #[test]
    fn triangular_splits_each_leg_into_ceil_or_floor_of_len_over_v() {
        let g = geometry();
        let ours = Shape::TRIANGULAR.path(&g, Split::AtMostV);
        let reference = Shape::TRIANGULAR.path(&g, Split::Reference);
        let w = Shape::TRIANGULAR.waypoints(&g);
        let legs = [distance(w[0], w[1]) / 0.03, distance(w[1], w[2]) / 0.03];
        assert_eq!(ours.len(), legs.iter().map(|l| l.ceil() as usize).sum::<usize>());
        assert_eq!(reference.len(), legs.iter().map(|l| l.floor() as usize).sum::<usize>());
        assert!(reference.len() < ours.len());
        // The apex is at the xy midpoint, at the apex height.
        let apex = ours.iter().cloned().fold([0.0f32; 3], |a, p| if p[2] > a[2] { p } else { a });
        assert!((apex[1] - 0.0).abs() < 1e-6 && (apex[2] - 0.08).abs() < 1e-6, "{apex:?}");
    }

    #[test]
    fn grid_has_the_reference_families() {
        let grid = reference_grid();
        assert_eq!(grid.len(), 71);
        assert_eq!(grid.iter().filter(|s| matches!(s, Shape::Arc3d { .. })).count(), 45);
        assert_eq!(grid.iter().filter(|s| matches!(s, Shape::Trapezoid { .. })).count(), 15);
    }

    #[test]
    fn arc_bulges_sideways_and_trapezoid_is_symmetric() {
        let g = geometry();
        let w = Shape::Arc3d { height: 0.06, alpha: 0.8, offset: 0.05 }.waypoints(&g);
        assert!((w[1][0] - (-0.05)).abs() < 1e-6 && (w[2][0] - (-0.05)).abs() < 1e-6, "{w:?}");
        let t = Shape::Trapezoid { height: 0.06, alpha: 0.8 }.waypoints(&g);
        assert!((t[1][1] - 0.06).abs() < 1e-5 && (t[2][1] + 0.06).abs() < 1e-5, "{t:?}");
    }

    #[test]
    fn place_reaching_ends_within_tolerance_in_steps_of_at_most_v() {
        let g = geometry();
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
        let g = geometry();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for mean in [[0.0; 3], [0.0, 0.03, 0.0], [0.03, 0.0, -0.01]] {
            for _ in 0..2000 {
                let a = constrained_action(&mut rng, mean, 0.01, g.direction, 0.03, g.start, &g.bounds, 1000);
                assert!((norm(a) - 0.03).abs() < 1e-6, "{}", norm(a));
                assert!(geometry::dot(a, g.direction) >= 0.0);
                assert!(g.bounds.contains(add(g.start, a)));
            }
        }
    }
}
