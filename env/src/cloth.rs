//! Cloth geometry: the particle lattice, its springs and triangles, in the cloth's own frame.

use serde::{Deserialize, Serialize};

use crate::config::ClothConfig;
use crate::error::{Error, Result};
use crate::math::point_in_polygon;

/// The three spring families of a mass-spring cloth.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SpringKind {
    /// Between lattice neighbours along x or y (stiffness `elastic`).
    Structural,
    /// Between diagonal neighbours (stiffness `elastic`).
    Shear,
    /// Between particles two apart along x or y (stiffness `bending`).
    Bending,
}

/// A spring between two particles.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spring {
    /// First particle.
    pub a: u32,
    /// Second particle.
    pub b: u32,
    /// Rest length in metres.
    pub rest: f32,
    /// Family (decides the stiffness).
    pub kind: SpringKind,
}

/// A cloth laid out flat in its own frame (centred at the origin of its bounding box).
#[derive(Clone, Debug, PartialEq)]
pub struct ClothMesh {
    /// Particle positions in the cloth frame (metres).
    pub rest: Vec<[f32; 2]>,
    /// Lattice cell of each particle (column, row).
    pub cells: Vec<[i32; 2]>,
    /// Springs, in a fixed order (the solver's Gauss-Seidel order).
    pub springs: Vec<Spring>,
    /// Triangles (counter-clockwise seen from above).
    pub triangles: Vec<[u32; 3]>,
    /// Lattice spacing along x and y in metres.
    pub spacing: [f32; 2],
    /// Half extents of the bounding box in the cloth frame.
    pub half_extents: [f32; 2],
}

impl ClothMesh {
    /// Builds the lattice of a cloth config: a rectangle, or the lattice clipped to its polygon.
    pub fn build(config: &ClothConfig) -> Result<Self> {
        match &config.polygon {
            None => Ok(Self::rectangle(config.width, config.height, config.resolution)),
            Some(polygon) => Self::polygon(polygon, config.resolution),
        }
    }

    /// A `width` x `height` rectangle with `nx` particles along x and square-ish cells.
    pub fn rectangle(width: f32, height: f32, nx: usize) -> Self {
        let ny = (((nx - 1) as f32 * height / width).round() as usize).max(2) + 1;
        let spacing = [width / (nx - 1) as f32, height / (ny - 1) as f32];
        let mut cells = Vec::with_capacity(nx * ny);
        for row in 0..ny as i32 {
            for col in 0..nx as i32 {
                cells.push([col, row]);
            }
        }
        let origin = [-width / 2.0, -height / 2.0];
        Self::from_cells(cells, origin, spacing)
    }

    /// The square lattice of `resolution` columns over the polygon's bounding box, keeping the
    /// particles inside the polygon (its boundary included).
    pub fn polygon(polygon: &[[f32; 2]], resolution: usize) -> Result<Self> {
        let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
        for v in polygon {
            for k in 0..2 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        let width = hi[0] - lo[0];
        if width <= 0.0 || hi[1] - lo[1] <= 0.0 {
            return Err(Error::config("cloth.polygon", "must enclose an area"));
        }
        let s = width / (resolution - 1) as f32;
        let rows = ((hi[1] - lo[1]) / s).floor() as i32 + 1;
        let tol = 1e-4 * s;
        let mut cells = Vec::new();
        for row in 0..rows {
            for col in 0..resolution as i32 {
                let p = [lo[0] + col as f32 * s, lo[1] + row as f32 * s];
                if point_in_polygon(p, polygon, tol) {
                    cells.push([col, row]);
                }
            }
        }
        if cells.len() < 9 {
            return Err(Error::config(
                "cloth.polygon",
                format!("holds only {} lattice points: raise cloth.resolution", cells.len()),
            ));
        }
        // Centre the cloth frame on the bounding box, like the rectangle.
        let centre = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
        let mut mesh = Self::from_cells(cells, [lo[0] - centre[0], lo[1] - centre[1]], [s, s]);
        mesh.half_extents = [width / 2.0, (hi[1] - lo[1]) / 2.0];
        Ok(mesh)
    }

    fn from_cells(cells: Vec<[i32; 2]>, origin: [f32; 2], spacing: [f32; 2]) -> Self {
        let index: std::collections::BTreeMap<[i32; 2], u32> =
            cells.iter().enumerate().map(|(i, c)| (*c, i as u32)).collect();
        let at = |c: [i32; 2]| index.get(&c).copied();
        let rest: Vec<[f32; 2]> = cells
            .iter()
            .map(|c| [origin[0] + c[0] as f32 * spacing[0], origin[1] + c[1] as f32 * spacing[1]])
            .collect();
        let dist = |a: u32, b: u32| {
            let (p, q) = (rest[a as usize], rest[b as usize]);
            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()
        };
        let mut springs = Vec::new();
        let mut triangles = Vec::new();
        let families: [(SpringKind, [i32; 2]); 6] = [
            (SpringKind::Structural, [1, 0]),
            (SpringKind::Structural, [0, 1]),
            (SpringKind::Shear, [1, 1]),
            (SpringKind::Shear, [-1, 1]),
            (SpringKind::Bending, [2, 0]),
            (SpringKind::Bending, [0, 2]),
        ];
        for (kind, d) in families {
            for (i, c) in cells.iter().enumerate() {
                if let Some(j) = at([c[0] + d[0], c[1] + d[1]]) {
                    let i = i as u32;
                    springs.push(Spring { a: i, b: j, rest: dist(i, j), kind });
                }
            }
        }
        for c in &cells {
            let corners = [at(*c), at([c[0] + 1, c[1]]), at([c[0] + 1, c[1] + 1]), at([c[0], c[1] + 1])];
            // Alternate the diagonal so the mesh has no preferred fold direction.
            let (t1, t2) = if (c[0] + c[1]) % 2 == 0 { ([0, 1, 2], [0, 2, 3]) } else { ([0, 1, 3], [1, 2, 3]) };
            for t in [t1, t2] {
                if let (Some(a), Some(b), Some(c)) = (corners[t[0]], corners[t[1]], corners[t[2]]) {
                    triangles.push([a, b, c]);
                }
            }
        }
        let half_extents = rest.iter().fold([0.0f32; 2], |h, p| [h[0].max(p[0].abs()), h[1].max(p[1].abs())]);
        Self { rest, cells, springs, triangles, spacing, half_extents }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.rest.len()
    }

    /// Whether the cloth has no particles (never true for a built cloth).
    pub fn is_empty(&self) -> bool {
        self.rest.is_empty()
    }

    /// The particle nearest to a cloth-frame point given in units of the half extents.
    pub fn nearest_particle(&self, corner: [f32; 2]) -> usize {
        let target = [corner[0] * self.half_extents[0], corner[1] * self.half_extents[1]];
        let d2 = |p: &[f32; 2]| (p[0] - target[0]).powi(2) + (p[1] - target[1]).powi(2);
        (0..self.len())
            .min_by(|&a, &b| d2(&self.rest[a]).total_cmp(&d2(&self.rest[b])).then(a.cmp(&b)))
            .expect("a built cloth has particles")
    }
}

/// A pants outline with 7 vertices (one leg pair, waist on top), 0.20 m wide, in metres.
pub fn pants_outline() -> Vec<[f32; 2]> {
    vec![[-0.10, 0.12], [-0.10, -0.12], [-0.02, -0.12], [0.0, 0.0], [0.02, -0.12], [0.10, -0.12], [0.10, 0.12]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_square_has_the_reference_lattice() {
        let mesh = ClothMesh::rectangle(0.2, 0.2, 25);
        assert_eq!(mesh.len(), 625);
        let count = |k| mesh.springs.iter().filter(|s| s.kind == k).count();
        assert_eq!(count(SpringKind::Structural), 2 * 24 * 25);
        assert_eq!(count(SpringKind::Shear), 2 * 24 * 24);
        assert_eq!(count(SpringKind::Bending), 2 * 23 * 25);
        assert_eq!(mesh.triangles.len(), 2 * 24 * 24);
        let corner = mesh.nearest_particle([-1.0, 1.0]);
        let c = mesh.rest[corner];
        assert!((c[0] + 0.1).abs() < 1e-6 && (c[1] - 0.1).abs() < 1e-6, "{c:?}");
    }

    #[test]
    fn pants_polygon_keeps_the_gap_between_the_legs() {
        let mesh = ClothMesh::polygon(&pants_outline(), 25).unwrap();
        // 25 x 29 lattice points in the bounding box, minus the gap between the legs.
        assert!(mesh.len() > 600 && mesh.len() < 25 * 29, "{}", mesh.len());
        // Nothing between the legs, near the bottom hem.
        assert!(mesh.rest.iter().all(|p| !(p[0].abs() < 0.015 && p[1] < -0.09)));
    }
}
