//! The convex hull of the flat cloth in the table plane (the paper's workspace cost c2).

use serde::{Deserialize, Serialize};

/// A convex polygon, counter-clockwise.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConvexHull {
    /// Vertices, counter-clockwise, without repetition.
    pub vertices: Vec<[f32; 2]>,
}

impl ConvexHull {
    /// The hull of the xy projections of `points` (Andrew's monotone chain).
    pub fn of(points: &[[f32; 3]]) -> Self {
        let mut p: Vec<[f32; 2]> = points.iter().map(|q| [q[0], q[1]]).collect();
        p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
        p.dedup();
        if p.len() < 3 {
            return Self { vertices: p };
        }
        let cross =
            |o: [f32; 2], a: [f32; 2], b: [f32; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
        let mut hull: Vec<[f32; 2]> = Vec::with_capacity(2 * p.len());
        for pass in 0..2 {
            let start = hull.len();
            let iter: Box<dyn Iterator<Item = &[f32; 2]>> =
                if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
            for &q in iter {
                while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0 {
                    hull.pop();
                }
                hull.push(q);
            }
            hull.pop();
        }
        Self { vertices: hull }
    }

    /// Signed distance from `p` to the hull's boundary: negative inside, positive outside
    /// (distance to the farthest violated edge line, exact enough for a containment test).
    pub fn signed_distance(&self, p: [f32; 2]) -> f32 {
        let n = self.vertices.len();
        let mut worst = f32::NEG_INFINITY;
        for i in 0..n {
            let (a, b) = (self.vertices[i], self.vertices[(i + 1) % n]);
            let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
            let len = (ex * ex + ey * ey).sqrt();
            if len == 0.0 {
                continue;
            }
            // Outward normal of a counter-clockwise edge.
            let d = ((p[0] - a[0]) * ey - (p[1] - a[1]) * ex) / len;
            worst = worst.max(d);
        }
        worst
    }

    /// Whether `p` lies inside the hull grown by `margin` metres.
    pub fn contains(&self, p: [f32; 2], margin: f32) -> bool {
        self.signed_distance(p) <= margin
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_hull_contains_its_inside_and_edge() {
        let pts: Vec<[f32; 3]> =
            (0..25).map(|i| [(i % 5) as f32 * 0.05 - 0.1, (i / 5) as f32 * 0.05 - 0.1, 0.0]).collect();
        let hull = ConvexHull::of(&pts);
        assert_eq!(hull.vertices.len(), 4);
        assert!(hull.contains([0.0, 0.0], 0.0));
        assert!(hull.contains([-0.1, 0.05], 0.001));
        assert!(!hull.contains([-0.102, 0.05], 0.001));
        assert!((hull.signed_distance([0.2, 0.0]) - 0.1).abs() < 1e-6);
    }
}
