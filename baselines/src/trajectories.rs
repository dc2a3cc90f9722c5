//! Pure path generators: the fixed shapes of the AdaFold paper and its reference code (the
//! geometry they start from, the constrained random step and the place reaching completion are
//! shared with the planners and live in `halffold_env`).
//!
//! Nothing here touches the simulator: a path is a list of gripper positions (metres), one per
//! action, starting *after* the first action (the start itself is not repeated). Every step of a
//! generated path is at most `v` long ([`Split::AtMostV`]) unless the reference split is asked for.

use serde::{Deserialize, Serialize};

use halffold_env::math::{add, distance, lerp, scale};
use halffold_env::FoldGeometry;

/// Reference code's default apex height of the triangular path, in metres.
pub const TRIANGULAR_HEIGHT: f32 = 0.08;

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

#[cfg(test)]
mod tests {
    use super::*;
    use halffold_env::actions_along;
    use halffold_env::math::norm;

    fn geometry() -> FoldGeometry {
        FoldGeometry::default_square()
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
}
