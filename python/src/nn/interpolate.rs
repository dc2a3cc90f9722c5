//! The interpolation of `halffold.nn.pointnet.knn_interpolate` in training (feature propagation):
//!
//!   y[b, m, :] = sum over j of  w[b, m, j] feat[b, idx[b, m, j], :],
//!
//! forward and backward (the gradients of `feat` and of the weights `w`, which torch derives from
//! the positions). Eager torch gathers the (B, M, k, C) neighbour features into memory, multiplies
//! and sums them, and its backward builds two more such tensors before scattering them back; here
//! each output row reads its k neighbours' rows once, and the backward adds into them in place.

use numpy::ndarray::{Array3, Ix3};
use numpy::{IntoPyArray, PyArray3, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use super::{check_indices, check_lengths, fast, run, sample_rows, slice, In3};

/// The shapes of one call: B samples, N coarse points of C features, M queries of k neighbours.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shape {
    pub b: usize,
    pub n: usize,
    pub m: usize,
    pub k: usize,
    /// Whether one neighbour table (batch 1) serves every sample.
    pub shared: bool,
    pub c: usize,
}

impl Shape {
    /// Checks the slices' lengths and the indices (an index outside [0, N) is an error).
    pub fn check(&self, feat: &[f32], idx: &[i64], w: &[f32]) -> Result<(), String> {
        let s = self;
        let idx_b = if s.shared { 1 } else { s.b };
        let lengths = [
            ("feat", feat.len(), s.b * s.n * s.c),
            ("idx", idx.len(), idx_b * s.m * s.k),
            ("w", w.len(), s.b * s.m * s.k),
        ];
        check_lengths("interpolate", s, &lengths)?;
        check_indices("interpolate", idx, s.n)
    }

    /// The index rows of sample `b`: (M k) indices, k per query.
    fn rows<'a>(&self, idx: &'a [i64], b: usize) -> &'a [i64] {
        sample_rows(idx, self.shared, b, self.m * self.k)
    }
}

/// The forward pass: y (B, M, C).
pub fn forward(s: &Shape, feat: &[f32], idx: &[i64], w: &[f32]) -> Vec<f32> {
    fast(
        #[inline(always)]
        || forward_impl(s, feat, idx, w),
    )
}

#[inline(always)]
fn forward_impl(s: &Shape, feat: &[f32], idx: &[i64], w: &[f32]) -> Vec<f32> {
    let c = s.c;
    let mut y = vec![0.0f32; s.b * s.m * c];
    for (b, yb) in y.chunks_exact_mut(s.m * c).enumerate() {
        let fb = &feat[b * s.n * c..][..s.n * c];
        let wb = &w[b * s.m * s.k..][..s.m * s.k];
        for ((ym, balls), wm) in yb.chunks_exact_mut(c).zip(s.rows(idx, b).chunks_exact(s.k)).zip(wb.chunks_exact(s.k))
        {
            for (&p, &wj) in balls.iter().zip(wm) {
                // from zero, one neighbour at a time: torch's sum over the neighbours
                for (yv, &fv) in ym.iter_mut().zip(&fb[p as usize * c..][..c]) {
                    *yv += fv * wj;
                }
            }
        }
    }
    y
}

/// The backward pass for the gradient `gy` (B, M, C) of [`forward`]'s y: (d feat (B, N, C),
/// d w (B, M, k)).
pub fn backward(s: &Shape, feat: &[f32], idx: &[i64], w: &[f32], gy: &[f32]) -> (Vec<f32>, Vec<f32>) {
    fast(
        #[inline(always)]
        || backward_impl(s, feat, idx, w, gy),
    )
}

#[inline(always)]
fn backward_impl(s: &Shape, feat: &[f32], idx: &[i64], w: &[f32], gy: &[f32]) -> (Vec<f32>, Vec<f32>) {
    let c = s.c;
    let (mut dfeat, mut dw) = (vec![0.0f32; s.b * s.n * c], vec![0.0f32; s.b * s.m * s.k]);
    for (b, (dfb, dwb)) in dfeat.chunks_exact_mut(s.n * c).zip(dw.chunks_exact_mut(s.m * s.k)).enumerate() {
        let fb = &feat[b * s.n * c..][..s.n * c];
        let (wb, gb) = (&w[b * s.m * s.k..][..s.m * s.k], &gy[b * s.m * c..][..s.m * c]);
        let balls = s.rows(idx, b).chunks_exact(s.k);
        for (((balls, wm), dwm), gm) in
            balls.zip(wb.chunks_exact(s.k)).zip(dwb.chunks_exact_mut(s.k)).zip(gb.chunks_exact(c))
        {
            for ((&p, &wj), dwj) in balls.iter().zip(wm).zip(dwm) {
                let p = p as usize;
                *dwj = dot(gm, &fb[p * c..][..c]);
                for (dv, &gv) in dfb[p * c..][..c].iter_mut().zip(gm) {
                    *dv += gv * wj;
                }
            }
        }
    }
    (dfeat, dw)
}

/// a · b, in eight lanes (so that the sum vectorises; its order is fixed).
#[inline(always)]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut lanes = [0.0f32; 8];
    let (a8, b8) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = a8.remainder().iter().zip(b8.remainder()).map(|(x, y)| x * y).sum();
    for (x, y) in a8.zip(b8) {
        for i in 0..8 {
            lanes[i] += x[i] * y[i];
        }
    }
    lanes.iter().sum::<f32>() + tail
}

/// The shapes and slices of both kernels' common inputs (feat, idx, w), checked.
#[allow(clippy::type_complexity)]
fn inputs<'a>(
    feat: &'a In3<'_>,
    idx: &'a PyReadonlyArray3<'_, i64>,
    w: &'a In3<'_>,
) -> PyResult<(Shape, &'a [f32], &'a [i64], &'a [f32])> {
    let (fs, is, ws) = (feat.shape(), idx.shape(), w.shape());
    let s = Shape { b: fs[0], n: fs[1], m: is[1], k: is[2], shared: is[0] == 1 && fs[0] != 1, c: fs[2] };
    if (is[0] != s.b && is[0] != 1) || ws != [s.b, s.m, s.k] || s.n == 0 {
        return Err(PyValueError::new_err(format!(
            "interpolate: shapes do not match: feat {fs:?}, idx {is:?}, w {ws:?}"
        )));
    }
    let (f, i, w) = (slice(feat, "interpolate: feat")?, slice(idx, "interpolate: idx")?, slice(w, "interpolate: w")?);
    s.check(f, i, w).map_err(PyValueError::new_err)?;
    Ok((s, f, i, w))
}

fn array(py: Python<'_>, dims: (usize, usize, usize), v: Vec<f32>) -> Bound<'_, PyArray3<f32>> {
    Array3::from_shape_vec(Ix3(dims.0, dims.1, dims.2), v).expect("dims match the values").into_pyarray(py)
}

/// The interpolation's forward (see the module docs): `feat` (B, N, C), `idx` (B or 1, M, k)
/// neighbours in N, `w` (B, M, k) their weights. Returns y (B, M, C).
#[pyfunction]
pub(super) fn interpolate_forward<'py>(
    py: Python<'py>,
    feat: In3<'py>,
    idx: PyReadonlyArray3<'py, i64>,
    w: In3<'py>,
) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let (s, f, i, w) = inputs(&feat, &idx, &w)?;
    let y = run(py, || forward(&s, f, i, w))?;
    Ok(array(py, (s.b, s.m, s.c), y))
}

/// The interpolation's backward for `gy` (B, M, C): (d feat (B, N, C), d w (B, M, k)).
#[pyfunction]
#[allow(clippy::type_complexity)]
pub(super) fn interpolate_backward<'py>(
    py: Python<'py>,
    feat: In3<'py>,
    idx: PyReadonlyArray3<'py, i64>,
    w: In3<'py>,
    gy: In3<'py>,
) -> PyResult<(Bound<'py, PyArray3<f32>>, Bound<'py, PyArray3<f32>>)> {
    let (s, f, i, w) = inputs(&feat, &idx, &w)?;
    if gy.shape() != [s.b, s.m, s.c] {
        return Err(PyValueError::new_err(format!(
            "interpolate: gy is {:?}, expected (B, M, C) = ({}, {}, {})",
            gy.shape(),
            s.b,
            s.m,
            s.c
        )));
    }
    let g = slice(&gy, "interpolate: gy")?;
    let (dfeat, dw) = run(py, || backward(&s, f, i, w, g))?;
    Ok((array(py, (s.b, s.n, s.c), dfeat), array(py, (s.b, s.m, s.k), dw)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(n: usize, seed: u32) -> Vec<f32> {
        (0..n).map(|i| (((i as u32).wrapping_mul(2654435761) ^ seed) % 1000) as f32 / 500.0 - 1.0).collect()
    }

    #[test]
    fn forward_is_the_weighted_sum_and_backward_its_derivative() {
        for shared in [false, true] {
            let s = Shape { b: 2, n: 5, m: 4, k: 3, shared, c: 11 }; // 11: the dot's lanes and its tail
            let feat = values(s.b * s.n * s.c, 1);
            let idx: Vec<i64> =
                (0..(if shared { 1 } else { s.b }) * s.m * s.k).map(|i| ((i * 7) % s.n) as i64).collect();
            let w = values(s.b * s.m * s.k, 2);
            s.check(&feat, &idx, &w).unwrap();
            let y = forward(&s, &feat, &idx, &w);
            let gy = values(y.len(), 3);
            let (dfeat, dw) = backward(&s, &feat, &idx, &w, &gy);
            let (mut want_df, mut want_dw) = (vec![0.0f64; dfeat.len()], vec![0.0f64; dw.len()]);
            for b in 0..s.b {
                for m in 0..s.m {
                    for ch in 0..s.c {
                        let mut want = 0.0f64;
                        for j in 0..s.k {
                            let p = s.rows(&idx, b)[m * s.k + j] as usize;
                            let (wi, fi) = ((b * s.m + m) * s.k + j, (b * s.n + p) * s.c + ch);
                            let g = gy[(b * s.m + m) * s.c + ch] as f64;
                            want += w[wi] as f64 * feat[fi] as f64;
                            want_df[fi] += w[wi] as f64 * g;
                            want_dw[wi] += feat[fi] as f64 * g;
                        }
                        let got = y[(b * s.m + m) * s.c + ch] as f64;
                        assert!((got - want).abs() < 1e-5, "y: {got} vs {want}");
                    }
                }
            }
            for (got, want) in dfeat.iter().zip(&want_df).chain(dw.iter().zip(&want_dw)) {
                assert!((*got as f64 - want).abs() < 1e-5, "{got} vs {want}");
            }
            assert!(want_df.iter().filter(|v| v.abs() > 1e-3).count() > 10);
        }
    }

    #[test]
    fn bad_indices_and_lengths_are_errors() {
        let s = Shape { b: 1, n: 3, m: 1, k: 2, shared: false, c: 1 };
        assert!(s.check(&[0.0; 3], &[0, 3], &[0.5; 2]).unwrap_err().contains("outside [0, 3)"));
        assert!(s.check(&[0.0; 2], &[0, 1], &[0.5; 2]).unwrap_err().contains("feat has 2 values"));
        assert!(s.check(&[0.0; 3], &[0, 2], &[0.5; 2]).is_ok());
    }
}
