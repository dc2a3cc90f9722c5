//! Polygon fitting in the table plane: occupancy grid of the cloth points, morphological
//! closing, outer contour of the largest component (Moore-neighbour tracing), greedy
//! simplification to `k` vertices (Visvalingam–Whyatt: drop the vertex whose removal
//! changes the area least), then corner refinement by intersecting lines fitted to the
//! contour between vertices. Works on the contour, so non-convex outlines (pants) are kept.

use super::CameraError;
use crate::math::{cross2, dot2, sub2, V2};

/// Options of the t = 0 polygon fit to the cloth's outline.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PolygonFitOptions {
    /// Occupancy grid cell (metres, > 0); a bit above the point spacing. Default 0.005.
    pub cell: f32,
    /// Closing radius in cells: bridges gaps between sparse points along the outline, but also
    /// fills concavities narrower than `2 * closing` cells (it would move a pants crotch), so
    /// the default is 0; interior holes never matter (only the outer contour is traced).
    pub closing: u32,
    /// Refine corners by line fits to the contour. Default true.
    pub refine: bool,
}

impl Default for PolygonFitOptions {
    fn default() -> Self {
        Self { cell: 0.005, closing: 0, refine: true }
    }
}

/// Largest grid the fit will allocate (cells).
const MAX_GRID_CELLS: usize = 1 << 24;

fn opt_err(field: &'static str, reason: impl Into<String>) -> CameraError {
    CameraError::InvalidOption { field, reason: reason.into() }
}

/// Fits a `vertices`-gon (>= 3) to the outline of `points` (table-plane xy), counter-clockwise.
pub fn fit_polygon(
    points: &[[f32; 2]],
    vertices: usize,
    opts: &PolygonFitOptions,
) -> Result<Vec<[f32; 2]>, CameraError> {
    if vertices < 3 {
        return Err(opt_err("vertices", format!("must be >= 3, got {vertices}")));
    }
    let traced = trace(points, opts)?;
    let contour = traced.centres;
    if contour.len() < vertices {
        return Err(CameraError::InvalidInput {
            field: "points",
            reason: format!("outline has only {} contour cells, fewer than {vertices} vertices", contour.len()),
        });
    }
    let keep = simplify_closed(&contour, vertices);
    let mut poly: Vec<V2> = if opts.refine {
        refine_corners(&contour, &traced.edge_points, &keep, opts.cell)
    } else {
        keep.iter().map(|&i| contour[i]).collect()
    };
    if signed_area(&poly) < 0.0 {
        poly.reverse();
    }
    Ok(poly)
}

/// A traced outline: contour cell centres, and per contour cell the input point that lies
/// furthest outwards (sub-cell accurate edge samples for the line fits).
struct Traced {
    centres: Vec<V2>,
    edge_points: Vec<V2>,
}

fn trace(points: &[[f32; 2]], opts: &PolygonFitOptions) -> Result<Traced, CameraError> {
    if !(opts.cell.is_finite() && opts.cell > 0.0) {
        return Err(opt_err("cell", format!("must be finite and > 0, got {}", opts.cell)));
    }
    if points.is_empty() {
        return Err(CameraError::InvalidInput { field: "points", reason: "no points".to_string() });
    }
    if points.iter().any(|p| !(p[0].is_finite() && p[1].is_finite())) {
        return Err(CameraError::InvalidInput { field: "points", reason: "points must be finite".to_string() });
    }
    let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
    for p in points {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let pad = opts.closing as usize + 2; // empty border: erosion and tracing never leave the grid
    let c = opts.cell;
    let nx = ((hi[0] - lo[0]) / c).floor() as usize + 1 + 2 * pad;
    let ny = ((hi[1] - lo[1]) / c).floor() as usize + 1 + 2 * pad;
    if nx.saturating_mul(ny) > MAX_GRID_CELLS {
        return Err(opt_err("cell", format!("grid of {nx}x{ny} cells is too large; use a larger cell")));
    }
    let ox = lo[0] - pad as f32 * c;
    let oy = lo[1] - pad as f32 * c;
    let mut grid = vec![false; nx * ny];
    let cell_index = |p: &[f32; 2]| {
        let i = (((p[0] - ox) / c) as usize).min(nx - 1);
        let j = (((p[1] - oy) / c) as usize).min(ny - 1);
        j * nx + i
    };
    let mut by_cell: Vec<(usize, u32)> = points.iter().enumerate().map(|(k, p)| (cell_index(p), k as u32)).collect();
    by_cell.sort_unstable();
    for &(ci, _) in &by_cell {
        grid[ci] = true;
    }
    let r = opts.closing as usize;
    if r > 0 {
        grid = morph(&grid, nx, ny, r, true);
        grid = morph(&grid, nx, ny, r, false);
    }
    let comp = largest_component(&grid, nx, ny);
    let cells = moore_trace(&comp, nx, ny);
    let centres: Vec<V2> = cells.iter().map(|&(i, j)| [ox + (i as f32 + 0.5) * c, oy + (j as f32 + 0.5) * c]).collect();
    // Outward normal from the contour's local direction; orientation from its signed area.
    let n = centres.len();
    let orient = if signed_area(&centres) >= 0.0 { 1.0 } else { -1.0 };
    let edge_points = (0..n)
        .map(|k| {
            let d = sub2(centres[(k + 2) % n], centres[(k + n - 2) % n]);
            let normal = [orient * d[1], -orient * d[0]];
            let ci = cells[k].1 * nx + cells[k].0;
            let lo = by_cell.partition_point(|e| e.0 < ci);
            let hi = by_cell.partition_point(|e| e.0 <= ci);
            // Closing may mark cells without points: keep the centre then.
            by_cell[lo..hi]
                .iter()
                .map(|&(_, pi)| points[pi as usize])
                .max_by(|a, b| dot2(*a, normal).total_cmp(&dot2(*b, normal)))
                .unwrap_or(centres[k])
        })
        .collect();
    Ok(Traced { centres, edge_points })
}

/// Square dilation (`dilate`) or erosion with radius `r`, separable (rows then columns).
fn morph(g: &[bool], nx: usize, ny: usize, r: usize, dilate: bool) -> Vec<bool> {
    let pass = |src: &[bool], along_x: bool| -> Vec<bool> {
        let mut out = vec![false; src.len()];
        for j in 0..ny {
            for i in 0..nx {
                let (n, pos) = if along_x { (nx, i) } else { (ny, j) };
                let a = pos.saturating_sub(r);
                let b = (pos + r).min(n - 1);
                let at = |q: usize| {
                    if along_x {
                        src[j * nx + q]
                    } else {
                        src[q * nx + i]
                    }
                };
                // Outside the grid counts as empty, so erosion near the border clears.
                let v = if dilate { (a..=b).any(at) } else { pos >= r && pos + r < n && (a..=b).all(at) };
                out[j * nx + i] = v;
            }
        }
        out
    };
    let tmp = pass(g, true);
    pass(&tmp, false)
}

/// The largest 8-connected component (ties: first in scan order).
fn largest_component(g: &[bool], nx: usize, ny: usize) -> Vec<bool> {
    let mut label = vec![0u32; g.len()];
    let mut best = (0usize, 0u32);
    let mut next = 0u32;
    let mut stack = Vec::new();
    for start in 0..g.len() {
        if !g[start] || label[start] != 0 {
            continue;
        }
        next += 1;
        label[start] = next;
        stack.push(start);
        let mut size = 0;
        while let Some(p) = stack.pop() {
            size += 1;
            let (i, j) = ((p % nx) as isize, (p / nx) as isize);
            for dj in -1..=1isize {
                for di in -1..=1isize {
                    let (a, b) = (i + di, j + dj);
                    if a < 0 || b < 0 || a >= nx as isize || b >= ny as isize {
                        continue;
                    }
                    let q = b as usize * nx + a as usize;
                    if g[q] && label[q] == 0 {
                        label[q] = next;
                        stack.push(q);
                    }
                }
            }
        }
        if size > best.0 {
            best = (size, next);
        }
    }
    label.iter().map(|&l| l != 0 && l == best.1).collect()
}

/// Moore-neighbour tracing of the outer boundary, with the stop rule "back at the start
/// cell about to repeat the first move". Grid must have an empty border.
fn moore_trace(g: &[bool], nx: usize, ny: usize) -> Vec<(usize, usize)> {
    // The 8 neighbours in a fixed rotational order.
    const DIRS: [(isize, isize); 8] = [(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1)];
    let Some(start) = g.iter().position(|&v| v) else {
        return Vec::new();
    };
    let start = ((start % nx) as isize, (start / nx) as isize);
    let set = |c: (isize, isize)| {
        c.0 >= 0 && c.1 >= 0 && (c.0 as usize) < nx && (c.1 as usize) < ny && g[c.1 as usize * nx + c.0 as usize]
    };
    let dir_index =
        |from: (isize, isize), to: (isize, isize)| DIRS.iter().position(|d| (from.0 + d.0, from.1 + d.1) == to);
    // The scan-order first cell has an empty cell before it (west).
    let mut back = (start.0 - 1, start.1);
    let mut cur = start;
    let mut out = vec![(start.0 as usize, start.1 as usize)];
    let mut first_move: Option<(isize, isize)> = None;
    let limit = 4 * g.len() + 8;
    for _ in 0..limit {
        let Some(k) = dir_index(cur, back) else { break };
        let mut found = None;
        for s in 1..=8 {
            let cand = (cur.0 + DIRS[(k + s) % 8].0, cur.1 + DIRS[(k + s) % 8].1);
            if set(cand) {
                let prev = (cur.0 + DIRS[(k + s - 1) % 8].0, cur.1 + DIRS[(k + s - 1) % 8].1);
                found = Some((cand, prev));
                break;
            }
        }
        let Some((next, prev)) = found else { break }; // single isolated cell
        match first_move {
            None => first_move = Some(next),
            Some(f) if cur == start && next == f => break,
            _ => {}
        }
        back = prev;
        cur = next;
        out.push((cur.0 as usize, cur.1 as usize));
    }
    if out.len() > 1 && out.last() == out.first() {
        out.pop();
    }
    out
}

/// Signed area (positive for counter-clockwise).
pub fn signed_area(poly: &[[f32; 2]]) -> f32 {
    let n = poly.len();
    (0..n).map(|i| cross2(poly[i], poly[(i + 1) % n])).sum::<f32>() * 0.5
}

/// Visvalingam–Whyatt on a closed polyline: indices (in contour order) of the `k` survivors.
pub fn simplify_closed(contour: &[[f32; 2]], k: usize) -> Vec<usize> {
    let n = contour.len();
    if n <= k {
        return (0..n).collect();
    }
    let mut prev: Vec<usize> = (0..n).map(|i| (i + n - 1) % n).collect();
    let mut next: Vec<usize> = (0..n).map(|i| (i + 1) % n).collect();
    let mut alive = vec![true; n];
    let tri =
        |p: usize, i: usize, q: usize| (cross2(sub2(contour[p], contour[i]), sub2(contour[q], contour[i]))).abs() * 0.5;
    let mut area: Vec<f32> = (0..n).map(|i| tri(prev[i], i, next[i])).collect();
    let mut remaining = n;
    while remaining > k {
        // O(n) scan per removal: contours here have a few hundred cells.
        let mut best = usize::MAX;
        for i in 0..n {
            if alive[i] && (best == usize::MAX || area[i] < area[best]) {
                best = i;
            }
        }
        let (p, q) = (prev[best], next[best]);
        alive[best] = false;
        next[p] = q;
        prev[q] = p;
        area[p] = tri(prev[p], p, q);
        area[q] = tri(p, q, next[q]);
        remaining -= 1;
    }
    (0..n).filter(|&i| alive[i]).collect()
}

/// Replaces each kept vertex by the intersection of total-least-squares lines fitted to the
/// middle of the two contour runs meeting there (staircase corners are biased otherwise).
fn refine_corners(contour: &[V2], edge_points: &[V2], keep: &[usize], cell: f32) -> Vec<V2> {
    let n = contour.len();
    let m = keep.len();
    // Line (point, unit direction) of the run from keep[e] to keep[e + 1].
    let lines: Vec<Option<(V2, V2)>> = (0..m)
        .map(|e| {
            let (a, b) = (keep[e], keep[(e + 1) % m]);
            let len = (b + n - a) % n;
            let trim = len * 15 / 100;
            let pts: Vec<V2> = (trim..=len.saturating_sub(trim)).map(|t| edge_points[(a + t) % n]).collect();
            fit_line(&pts)
        })
        .collect();
    (0..m)
        .map(|v| {
            let original = contour[keep[v]];
            let (Some(l0), Some(l1)) = (lines[(v + m - 1) % m], lines[v]) else {
                return original;
            };
            let denom = cross2(l0.1, l1.1);
            if denom.abs() < 0.2 {
                return original; // nearly parallel edges: the intersection is ill-conditioned
            }
            let t = cross2(sub2(l1.0, l0.0), l1.1) / denom;
            let x = [l0.0[0] + t * l0.1[0], l0.0[1] + t * l0.1[1]];
            let d = sub2(x, original);
            if dot2(d, d).sqrt() > 4.0 * cell {
                original
            } else {
                x
            }
        })
        .collect()
}

/// Total-least-squares line through `pts`: (centroid, unit direction).
fn fit_line(pts: &[V2]) -> Option<(V2, V2)> {
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f32;
    let c = [pts.iter().map(|p| p[0]).sum::<f32>() / n, pts.iter().map(|p| p[1]).sum::<f32>() / n];
    let (mut sxx, mut syy, mut sxy) = (0.0f32, 0.0f32, 0.0f32);
    for p in pts {
        let d = sub2(*p, c);
        sxx += d[0] * d[0];
        syy += d[1] * d[1];
        sxy += d[0] * d[1];
    }
    if sxx + syy <= 0.0 {
        return None;
    }
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    Some((c, [theta.cos(), theta.sin()]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Jittered samples (about 3 mm apart) filling `poly`.
    fn fill(poly: &[V2], rng: &mut ChaCha8Rng) -> Vec<V2> {
        let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
        for p in poly {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let h = 0.003;
        let mut out = Vec::new();
        let mut y = lo[1];
        while y <= hi[1] {
            let mut x = lo[0];
            while x <= hi[0] {
                let q = [x + rng.random_range(-0.001..0.001), y + rng.random_range(-0.001..0.001)];
                if crate::math::point_in_polygon(q, poly, 0.0) {
                    out.push(q);
                }
                x += h;
            }
            y += h;
        }
        out
    }

    fn rotate(poly: &[V2], deg: f32, offset: V2) -> Vec<V2> {
        let (s, c) = deg.to_radians().sin_cos();
        poly.iter().map(|p| [c * p[0] - s * p[1] + offset[0], s * p[0] + c * p[1] + offset[1]]).collect()
    }

    /// Largest distance from a true vertex to its nearest fitted vertex.
    fn max_vertex_error(truth: &[V2], fit: &[V2]) -> f32 {
        truth
            .iter()
            .map(|t| fit.iter().map(|f| dot2(sub2(*t, *f), sub2(*t, *f)).sqrt()).fold(f32::INFINITY, f32::min))
            .fold(0.0, f32::max)
    }

    #[test]
    fn finds_corners_of_rotated_rectangles() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let rect = [[-0.1, -0.07], [0.1, -0.07], [0.1, 0.07], [-0.1, 0.07]];
        let mut worst = 0.0f32;
        for deg in [-45.0, -30.0, -17.0, -5.0, 0.0, 8.0, 22.5, 37.0, 45.0] {
            let truth = rotate(&rect, deg, [0.01, -0.02]);
            let pts = fill(&truth, &mut rng);
            let fit = fit_polygon(&pts, 4, &PolygonFitOptions::default()).unwrap();
            assert_eq!(fit.len(), 4);
            assert!(signed_area(&fit) > 0.0);
            let e = max_vertex_error(&truth, &fit);
            worst = worst.max(e);
            assert!(e < 0.01, "rotation {deg}: corner error {e} m, fit {fit:?}");
        }
        println!("rectangle corner error, worst over rotations: {:.1} mm", worst * 1e3);
    }

    #[test]
    fn finds_seven_vertices_of_pants() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        // Waist on top, two legs, crotch at (0, -0.02): non-convex.
        let pants =
            [[-0.12, -0.15], [-0.03, -0.15], [0.0, -0.02], [0.03, -0.15], [0.12, -0.15], [0.10, 0.10], [-0.10, 0.10]];
        assert!(signed_area(&pants) > 0.0);
        for deg in [0.0, 20.0, -35.0] {
            let truth = rotate(&pants, deg, [0.0, 0.0]);
            let pts = fill(&truth, &mut rng);
            let fit = fit_polygon(&pts, 7, &PolygonFitOptions::default()).unwrap();
            assert_eq!(fit.len(), 7);
            let e = max_vertex_error(&truth, &fit);
            println!("pants rotation {deg}: worst vertex error {:.1} mm", e * 1e3);
            assert!(e < 0.01, "rotation {deg}: vertex error {e} m, fit {fit:?}");
            // The crotch stays concave: the fitted area is near the true one, far below the hull's.
            let rel = (signed_area(&fit) - signed_area(&truth)).abs() / signed_area(&truth);
            assert!(rel < 0.05, "area error {rel}");
        }
    }

    #[test]
    fn polygon_fit_rejects_bad_input() {
        assert!(matches!(
            fit_polygon(&[], 4, &PolygonFitOptions::default()),
            Err(CameraError::InvalidInput { field: "points", .. })
        ));
        assert!(matches!(
            fit_polygon(&[[0.0, 0.0]], 2, &PolygonFitOptions::default()),
            Err(CameraError::InvalidOption { field: "vertices", .. })
        ));
        let bad = PolygonFitOptions { cell: 0.0, ..Default::default() };
        assert!(matches!(fit_polygon(&[[0.0, 0.0]], 4, &bad), Err(CameraError::InvalidOption { field: "cell", .. })));
        let tiny = PolygonFitOptions { cell: 1e-6, ..Default::default() };
        assert!(matches!(
            fit_polygon(&[[0.0, 0.0], [1.0, 1.0]], 4, &tiny),
            Err(CameraError::InvalidOption { field: "cell", .. })
        ));
    }

    #[test]
    fn signed_area_of_a_ccw_square() {
        // (Its containment and distance checks moved to `math`, beside the one point-in-polygon test.)
        let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert!((signed_area(&sq) - 1.0).abs() < 1e-6);
    }
}
