//! Small vector helpers on `[f32; 3]` and `[f32; 2]`, shared by the task, the cameras, the
//! fold geometry and the planners (plain arithmetic, so results do not depend on a maths crate).

/// A 3-D vector or point (metres).
pub type V3 = [f32; 3];
/// A 2-D vector or point in the table plane (metres).
pub type V2 = [f32; 2];

/// a + b
#[inline]
pub fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// a - b
#[inline]
pub fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// s · a
#[inline]
pub fn scale(a: V3, s: f32) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// a · b
#[inline]
pub fn dot(a: V3, b: V3) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// a × b
#[inline]
pub fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// |a|
#[inline]
pub fn norm(a: V3) -> f32 {
    dot(a, a).sqrt()
}

/// |a - b|
#[inline]
pub fn distance(a: V3, b: V3) -> f32 {
    norm(sub(a, b))
}

/// a + t (b - a)
#[inline]
pub fn lerp(a: V3, b: V3, t: f32) -> V3 {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t]
}

/// Cosine of the angle between a and b (0 if either is zero).
#[inline]
pub fn cosine(a: V3, b: V3) -> f32 {
    let n = norm(a) * norm(b);
    if n > 0.0 {
        dot(a, b) / n
    } else {
        0.0
    }
}

/// Unit vector, or `None` for (near) zero or non-finite length.
#[inline]
pub fn normalize(a: V3) -> Option<V3> {
    let n = norm(a);
    if n > 1e-12 && n.is_finite() {
        Some(scale(a, 1.0 / n))
    } else {
        None
    }
}

/// Whether every component is finite.
#[inline]
pub fn finite3(a: V3) -> bool {
    a.iter().all(|v| v.is_finite())
}

/// a - b in the plane.
#[inline]
pub fn sub2(a: V2, b: V2) -> V2 {
    [a[0] - b[0], a[1] - b[1]]
}

/// a · b in the plane.
#[inline]
pub fn dot2(a: V2, b: V2) -> f32 {
    a[0] * b[0] + a[1] * b[1]
}

/// The z component of a × b in the plane.
#[inline]
pub fn cross2(a: V2, b: V2) -> f32 {
    a[0] * b[1] - a[1] * b[0]
}

/// Whether `p` lies inside `polygon` (even-odd rule) or within `tol` of its boundary: the one
/// point-in-polygon test of the crate (cloth outlines and the cameras' fitted polygons).
pub fn point_in_polygon(p: V2, polygon: &[V2], tol: f32) -> bool {
    distance_to_polygon(p, polygon) <= tol || crosses_odd(p, polygon)
}

/// Distance from `p` to the boundary of `polygon` (infinite for an empty one).
pub fn distance_to_polygon(p: V2, polygon: &[V2]) -> f32 {
    let n = polygon.len();
    (0..n).map(|i| segment_distance(p, polygon[i], polygon[(i + 1) % n])).fold(f32::INFINITY, f32::min)
}

fn segment_distance(p: V2, a: V2, b: V2) -> f32 {
    let (ab, ap) = (sub2(b, a), sub2(p, a));
    let len2 = dot2(ab, ab);
    let t = if len2 > 0.0 { (dot2(ap, ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    let d = [ap[0] - t * ab[0], ap[1] - t * ab[1]];
    dot2(d, d).sqrt()
}

/// Whether a ray from `p` towards +x crosses the polygon's edges an odd number of times.
fn crosses_odd(p: V2, polygon: &[V2]) -> bool {
    let n = polygon.len();
    let mut inside = false;
    for i in 0..n {
        let (a, b) = (polygon[i], polygon[(i + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_in_polygon_and_distance() {
        let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert!(point_in_polygon([0.5, 0.5], &sq, 0.0) && !point_in_polygon([1.5, 0.5], &sq, 0.0));
        assert!((distance_to_polygon([0.5, 0.2], &sq) - 0.2).abs() < 1e-6);
        // Within the tolerance of the boundary counts, outside of it does not.
        assert!(point_in_polygon([1.05, 0.5], &sq, 0.06) && !point_in_polygon([1.05, 0.5], &sq, 0.04));
    }
}
