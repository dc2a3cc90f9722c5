//! A fused kernel of `halffold.nn`'s PointNet++ training: the per-neighbour part of a set
//! abstraction whose MLP has two layers after the first (the `small` and `paper` sizes),
//!
//!   y[b, m, :] = max over j of  W2 relu(W1 relu(f[b, nb[b, m, j], :] + c[b, m, :]) + b1) + b2,
//!
//! forward and backward. Eager torch builds the (B, M, k, C) tensors of every neighbour, their
//! ReLUs and the max's one-hot gradient in memory for the whole batch; here one sample's balls at a
//! time go through both layers as matrix products (ndarray's, with matrixmultiply's kernels for the
//! CPU it runs on) on buffers that stay in the cache, and the backward pass recomputes them rather
//! than reading them back from memory (writing them out in the forward pass costs more). The max
//! routes each channel's gradient to its first maximal neighbour, as torch's `max` does. At the
//! `small` size's widths, [`super::ball_mlp_fixed`] does the same without matrix products.

use numpy::ndarray::linalg::general_mat_mul;
use numpy::ndarray::{Array1, Array2, Array3, ArrayView2, ArrayViewMut2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use super::ball_mlp_fixed as fixed;
use super::{check_indices, check_lengths, fast, run, sample_rows, slice, In3};

/// The shapes of one call: B samples of N points, M centres of k neighbours, widths d0 -> d1 -> d2.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shape {
    pub b: usize,
    pub n: usize,
    pub m: usize,
    pub k: usize,
    /// Whether one neighbour table (batch 1) serves every sample.
    pub shared: bool,
    pub d0: usize,
    pub d1: usize,
    pub d2: usize,
}

/// The weights, row-major as torch keeps them: `w1` (d1, d0), `w2` (d2, d1).
pub struct Weights<'a> {
    pub w1: &'a [f32],
    pub b1: &'a [f32],
    pub w2: &'a [f32],
    pub b2: &'a [f32],
}

/// The gradients of one backward call.
pub struct Grads {
    pub f: Vec<f32>,
    pub c: Vec<f32>,
    pub w1: Vec<f32>,
    pub b1: Vec<f32>,
    pub w2: Vec<f32>,
    pub b2: Vec<f32>,
}

impl Shape {
    /// Checks the slices' lengths and the neighbour indices (an index outside [0, N) is an error).
    pub fn check(&self, f: &[f32], c: &[f32], nb: &[i64], w: &Weights<'_>) -> Result<(), String> {
        let s = self;
        let nb_b = if s.shared { 1 } else { s.b };
        let lengths = [
            ("f", f.len(), s.b * s.n * s.d0),
            ("c", c.len(), s.b * s.m * s.d0),
            ("nb", nb.len(), nb_b * s.m * s.k),
            ("w1", w.w1.len(), s.d1 * s.d0),
            ("b1", w.b1.len(), s.d1),
            ("w2", w.w2.len(), s.d2 * s.d1),
            ("b2", w.b2.len(), s.d2),
        ];
        check_lengths("ball_mlp", s, &lengths)?;
        if s.k == 0 || s.k > 256 {
            return Err(format!("ball_mlp: k = {} neighbours, expected 1 to 256", s.k));
        }
        check_indices("ball_mlp", nb, s.n)
    }

    /// The balls of sample `b`: (M k) indices, k per centre.
    pub(super) fn balls<'a>(&self, nb: &'a [i64], b: usize) -> &'a [i64] {
        sample_rows(nb, self.shared, b, self.m * self.k)
    }
}

/// torch's ReLU: a NaN stays a NaN (never silently zero).
#[inline(always)]
pub(super) fn relu(v: f32) -> f32 {
    if v < 0.0 {
        0.0
    } else {
        v
    }
}

/// The running max over a ball: neighbour `j`'s outputs `o` into the max `y` so far, `arg` the
/// neighbour of each channel's max.
#[inline(always)]
pub(super) fn take_max(y: &mut [f32], arg: &mut [u8], o: &[f32], j: usize) {
    for ((yv, av), &ov) in y.iter_mut().zip(arg.iter_mut()).zip(o) {
        // strictly greater: ties go to the first neighbour, as torch's max does
        let gt = ov > *yv || ov.is_nan(); // a NaN wins, as in torch's max
        *yv = if gt { ov } else { *yv };
        *av = if gt { j as u8 } else { *av };
    }
}

/// The first layer's ReLU backward for one neighbour: its input gradient `dx` where its input
/// `x` was on, added to the point's gradient `gp` and the centre's `gc` (x = relu(f_p + c_m)).
#[inline(always)]
pub(super) fn first_relu_back(gp: &mut [f32], gc: &mut [f32], dx: &[f32], x: &[f32]) {
    for (((gpv, gcv), &dv), &xv) in gp.iter_mut().zip(gc.iter_mut()).zip(dx).zip(x) {
        let d = if xv <= 0.0 { 0.0 } else { dv };
        *gpv += d;
        *gcv += d;
    }
}

/// Row-major (rows, cols) views of a slice.
pub(super) fn view(x: &[f32], rows: usize, cols: usize) -> ArrayView2<'_, f32> {
    ArrayView2::from_shape((rows, cols), x).expect("rows x cols")
}

pub(super) fn view_mut(x: &mut [f32], rows: usize, cols: usize) -> ArrayViewMut2<'_, f32> {
    ArrayViewMut2::from_shape((rows, cols), x).expect("rows x cols")
}

/// One sample's neighbours through the first two layers: `xs` (M k, d0) = relu(f[nb] + c) and
/// `hs` (M k, d1) = relu(xs W1ᵀ + b1), row m k + j for neighbour j of centre m.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn layers(s: &Shape, f: &[f32], c: &[f32], nb: &[i64], w: &Weights<'_>, b: usize, xs: &mut [f32], hs: &mut [f32]) {
    let (d0, d1, rows) = (s.d0, s.d1, s.m * s.k);
    let fb = &f[b * s.n * d0..][..s.n * d0];
    for (m, (balls, x)) in s.balls(nb, b).chunks_exact(s.k).zip(xs.chunks_exact_mut(s.k * d0)).enumerate() {
        let cm = &c[(b * s.m + m) * d0..][..d0];
        for (&p, x) in balls.iter().zip(x.chunks_exact_mut(d0)) {
            let fp = &fb[p as usize * d0..][..d0];
            for i in 0..d0 {
                x[i] = relu(fp[i] + cm[i]);
            }
        }
    }
    for h in hs.chunks_exact_mut(d1) {
        h.copy_from_slice(w.b1);
    }
    let mut hv = view_mut(hs, rows, d1);
    general_mat_mul(1.0, &view(xs, rows, d0), &view(w.w1, d1, d0).t(), 1.0, &mut hv);
    for v in hs.iter_mut() {
        *v = relu(*v);
    }
}

/// The forward pass: y (B, M, d2) before the set abstraction's last ReLU, and which neighbour gave
/// each channel's max (B, M, d2), for [`backward`].
pub fn forward(s: &Shape, f: &[f32], c: &[f32], nb: &[i64], w: &Weights<'_>) -> (Vec<f32>, Vec<u8>) {
    fast(
        #[inline(always)]
        || match (s.d0, s.d1, s.d2) {
            (16, 16, 32) => fixed::forward::<16, 16, 32>(s, f, c, nb, w),
            (32, 32, 64) => fixed::forward::<32, 32, 64>(s, f, c, nb, w),
            _ => forward_impl(s, f, c, nb, w),
        },
    )
}

#[inline(always)]
fn forward_impl(s: &Shape, f: &[f32], c: &[f32], nb: &[i64], w: &Weights<'_>) -> (Vec<f32>, Vec<u8>) {
    let (d1, d2, rows) = (s.d1, s.d2, s.m * s.k);
    let mut y = vec![0.0f32; s.b * s.m * d2];
    let mut arg = vec![0u8; s.b * s.m * d2];
    let (mut xs, mut hs, mut os) = (vec![0.0; rows * s.d0], vec![0.0; rows * d1], vec![0.0; rows * d2]);
    for b in 0..s.b {
        layers(s, f, c, nb, w, b, &mut xs, &mut hs);
        for o in os.chunks_exact_mut(d2) {
            o.copy_from_slice(w.b2);
        }
        general_mat_mul(1.0, &view(&hs, rows, d1), &view(w.w2, d2, d1).t(), 1.0, &mut view_mut(&mut os, rows, d2));
        for m in 0..s.m {
            let at = (b * s.m + m) * d2;
            let (ym, am) = (&mut y[at..at + d2], &mut arg[at..at + d2]);
            ym.copy_from_slice(&os[m * s.k * d2..][..d2]);
            for j in 1..s.k {
                take_max(ym, am, &os[(m * s.k + j) * d2..][..d2], j);
            }
        }
    }
    (y, arg)
}

/// The backward pass for the gradient `gy` (B, M, d2) of [`forward`]'s y. Each sample's first
/// two layers are recomputed (they stay in the cache) rather than kept from the forward pass.
pub fn backward(s: &Shape, f: &[f32], c: &[f32], nb: &[i64], w: &Weights<'_>, arg: &[u8], gy: &[f32]) -> Grads {
    fast(
        #[inline(always)]
        || match (s.d0, s.d1, s.d2) {
            (16, 16, 32) => fixed::backward::<16, 16, 32>(s, f, c, nb, w, arg, gy),
            (32, 32, 64) => fixed::backward::<32, 32, 64>(s, f, c, nb, w, arg, gy),
            _ => backward_impl(s, f, c, nb, w, arg, gy),
        },
    )
}

#[inline(always)]
fn backward_impl(s: &Shape, f: &[f32], c: &[f32], nb: &[i64], w: &Weights<'_>, arg: &[u8], gy: &[f32]) -> Grads {
    let (d0, d1, d2, rows) = (s.d0, s.d1, s.d2, s.m * s.k);
    let mut g = Grads {
        f: vec![0.0; s.b * s.n * d0],
        c: vec![0.0; s.b * s.m * d0],
        w1: vec![0.0; d1 * d0],
        b1: vec![0.0; d1],
        w2: vec![0.0; d2 * d1],
        b2: vec![0.0; d2],
    };
    let (mut xs, mut hs) = (vec![0.0; rows * d0], vec![0.0; rows * d1]);
    let (mut dos, mut dhs, mut dxs) = (vec![0.0; rows * d2], vec![0.0; rows * d1], vec![0.0; rows * d0]);
    for b in 0..s.b {
        layers(s, f, c, nb, w, b, &mut xs, &mut hs);
        // The max: each output channel's gradient reaches its one neighbour (dO is zero elsewhere).
        dos.fill(0.0);
        for m in 0..s.m {
            let at = (b * s.m + m) * d2;
            for ch in 0..d2 {
                dos[(m * s.k + arg[at + ch] as usize) * d2 + ch] = gy[at + ch];
            }
            for (acc, &gv) in g.b2.iter_mut().zip(&gy[at..at + d2]) {
                *acc += gv;
            }
        }
        let (dov, hv) = (view(&dos, rows, d2), view(&hs, rows, d1));
        general_mat_mul(1.0, &dov.t(), &hv, 1.0, &mut view_mut(&mut g.w2, d2, d1));
        general_mat_mul(1.0, &dov, &view(w.w2, d2, d1), 0.0, &mut view_mut(&mut dhs, rows, d1));
        for (dh, &h) in dhs.iter_mut().zip(&hs) {
            *dh = if h <= 0.0 { 0.0 } else { *dh }; // the second ReLU passes nothing where it was off
        }
        for dh in dhs.chunks_exact(d1) {
            for (acc, &v) in g.b1.iter_mut().zip(dh) {
                *acc += v;
            }
        }
        let (dhv, xv) = (view(&dhs, rows, d1), view(&xs, rows, d0));
        general_mat_mul(1.0, &dhv.t(), &xv, 1.0, &mut view_mut(&mut g.w1, d1, d0));
        general_mat_mul(1.0, &dhv, &view(w.w1, d1, d0), 0.0, &mut view_mut(&mut dxs, rows, d0));
        let gf = &mut g.f[b * s.n * d0..][..s.n * d0];
        let balls = s.balls(nb, b).chunks_exact(s.k);
        for (m, ((balls, dx), x)) in balls.zip(dxs.chunks_exact(s.k * d0)).zip(xs.chunks_exact(s.k * d0)).enumerate() {
            let gc = &mut g.c[(b * s.m + m) * d0..][..d0];
            for ((&p, dx), x) in balls.iter().zip(dx.chunks_exact(d0)).zip(x.chunks_exact(d0)) {
                first_relu_back(&mut gf[p as usize * d0..][..d0], gc, dx, x);
            }
        }
    }
    g
}

/// The shapes and slices of both kernels' common inputs (f, c, nb and the weights), checked.
#[allow(clippy::type_complexity)]
fn inputs<'a>(
    f: &'a In3<'_>,
    c: &'a In3<'_>,
    nb: &'a PyReadonlyArray3<'_, i64>,
    [w1, w2]: [&'a PyReadonlyArray2<'_, f32>; 2],
    [b1, b2]: [&'a PyReadonlyArray1<'_, f32>; 2],
) -> PyResult<(Shape, &'a [f32], &'a [f32], &'a [i64], Weights<'a>)> {
    use numpy::PyUntypedArrayMethods;
    let (fs, cs, ns) = (f.shape(), c.shape(), nb.shape());
    let s = Shape {
        b: fs[0],
        n: fs[1],
        m: cs[1],
        k: ns[2],
        shared: ns[0] == 1 && fs[0] != 1,
        d0: fs[2],
        d1: w1.shape()[0],
        d2: w2.shape()[0],
    };
    if cs[0] != s.b
        || cs[2] != s.d0
        || ns[1] != s.m
        || (ns[0] != s.b && ns[0] != 1)
        || w1.shape()[1] != s.d0
        || w2.shape()[1] != s.d1
    {
        return Err(PyValueError::new_err(format!(
            "ball_mlp: shapes do not match: f {fs:?}, c {cs:?}, nb {ns:?}, w1 {:?}, w2 {:?}",
            w1.shape(),
            w2.shape()
        )));
    }
    let (fs, cs, ns) = (slice(f, "ball_mlp: f")?, slice(c, "ball_mlp: c")?, slice(nb, "ball_mlp: nb")?);
    let w = Weights {
        w1: slice(w1, "ball_mlp: w1")?,
        b1: slice(b1, "ball_mlp: b1")?,
        w2: slice(w2, "ball_mlp: w2")?,
        b2: slice(b2, "ball_mlp: b2")?,
    };
    s.check(fs, cs, ns, &w).map_err(PyValueError::new_err)?;
    Ok((s, fs, cs, ns, w))
}

/// The fused set-abstraction MLP's forward (see the module docs): `f` (B, N, d0) the first
/// layer's per-point part, `c` (B, M, d0) its per-centre part, `nb` (B or 1, M, k) the balls,
/// `w1` (d1, d0), `b1` (d1,), `w2` (d2, d1), `b2` (d2,). Returns (y (B, M, d2), arg (B, M, d2)).
#[pyfunction]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub(super) fn ball_mlp_forward<'py>(
    py: Python<'py>,
    f: In3<'py>,
    c: In3<'py>,
    nb: PyReadonlyArray3<'py, i64>,
    w1: PyReadonlyArray2<'py, f32>,
    b1: PyReadonlyArray1<'py, f32>,
    w2: PyReadonlyArray2<'py, f32>,
    b2: PyReadonlyArray1<'py, f32>,
) -> PyResult<(Bound<'py, PyArray3<f32>>, Bound<'py, PyArray3<u8>>)> {
    let (s, fs, cs, ns, w) = inputs(&f, &c, &nb, [&w1, &w2], [&b1, &b2])?;
    let (y, arg) = run(py, || forward(&s, fs, cs, ns, &w))?;
    let dims = (s.b, s.m, s.d2);
    Ok((
        Array3::from_shape_vec(dims, y).expect("b x m x d2").into_pyarray(py),
        Array3::from_shape_vec(dims, arg).expect("b x m x d2").into_pyarray(py),
    ))
}

/// The fused set-abstraction MLP's backward for `gy` (B, M, d2), with the forward's inputs and
/// `arg`: the gradients (f, c, w1, b1, w2, b2).
#[pyfunction]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub(super) fn ball_mlp_backward<'py>(
    py: Python<'py>,
    f: In3<'py>,
    c: In3<'py>,
    nb: PyReadonlyArray3<'py, i64>,
    w1: PyReadonlyArray2<'py, f32>,
    b1: PyReadonlyArray1<'py, f32>,
    w2: PyReadonlyArray2<'py, f32>,
    b2: PyReadonlyArray1<'py, f32>,
    arg: PyReadonlyArray3<'py, u8>,
    gy: In3<'py>,
) -> PyResult<(
    Bound<'py, PyArray3<f32>>,
    Bound<'py, PyArray3<f32>>,
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<f32>>,
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<f32>>,
)> {
    let (s, fs, cs, ns, w) = inputs(&f, &c, &nb, [&w1, &w2], [&b1, &b2])?;
    let (args, gys) = (slice(&arg, "ball_mlp: arg")?, slice(&gy, "ball_mlp: gy")?);
    let out = s.b * s.m * s.d2;
    if args.len() != out || gys.len() != out || args.iter().any(|&a| a as usize >= s.k) {
        return Err(PyValueError::new_err(format!(
            "ball_mlp: arg and gy must be (B, M, d2) = ({}, {}, {}) from forward",
            s.b, s.m, s.d2
        )));
    }
    let g = run(py, || backward(&s, fs, cs, ns, &w, args, gys))?;
    Ok((
        Array3::from_shape_vec((s.b, s.n, s.d0), g.f).expect("b x n x d0").into_pyarray(py),
        Array3::from_shape_vec((s.b, s.m, s.d0), g.c).expect("b x m x d0").into_pyarray(py),
        Array2::from_shape_vec((s.d1, s.d0), g.w1).expect("d1 x d0").into_pyarray(py),
        Array1::from_vec(g.b1).into_pyarray(py),
        Array2::from_shape_vec((s.d2, s.d1), g.w2).expect("d2 x d1").into_pyarray(py),
        Array1::from_vec(g.b2).into_pyarray(py),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A direct transcription of the formula, neighbour by neighbour (no skipped zeros).
    fn reference(s: &Shape, f: &[f32], c: &[f32], nb: &[i64], w: &Weights<'_>) -> Vec<f32> {
        let mut y = vec![f32::NEG_INFINITY; s.b * s.m * s.d2];
        for b in 0..s.b {
            for m in 0..s.m {
                for j in 0..s.k {
                    let p = nb[((if s.shared { 0 } else { b }) * s.m + m) * s.k + j] as usize;
                    let x: Vec<f32> = (0..s.d0)
                        .map(|i| (f[(b * s.n + p) * s.d0 + i] + c[(b * s.m + m) * s.d0 + i]).max(0.0))
                        .collect();
                    let h: Vec<f32> = (0..s.d1)
                        .map(|o| (w.b1[o] + (0..s.d0).map(|i| w.w1[o * s.d0 + i] * x[i]).sum::<f32>()).max(0.0))
                        .collect();
                    for ch in 0..s.d2 {
                        let v = w.b2[ch] + (0..s.d1).map(|i| w.w2[ch * s.d1 + i] * h[i]).sum::<f32>();
                        let yv = &mut y[(b * s.m + m) * s.d2 + ch];
                        *yv = yv.max(v);
                    }
                }
            }
        }
        y
    }

    fn values(n: usize, seed: u32) -> Vec<f32> {
        (0..n).map(|i| (((i as u32).wrapping_mul(2654435761) ^ seed) % 1000) as f32 / 500.0 - 1.0).collect()
    }

    #[test]
    fn forward_matches_the_formula_and_backward_its_finite_differences() {
        let s = Shape { b: 2, n: 7, m: 3, k: 4, shared: false, d0: 5, d1: 6, d2: 4 };
        let (f, c) = (values(s.b * s.n * s.d0, 1), values(s.b * s.m * s.d0, 2));
        let nb: Vec<i64> = (0..s.b * s.m * s.k).map(|i| ((i * 3) % s.n) as i64).collect();
        let (w1, b1, w2, b2) = (values(30, 3), values(6, 4), values(24, 5), values(4, 6));
        let w = Weights { w1: &w1, b1: &b1, w2: &w2, b2: &b2 };
        s.check(&f, &c, &nb, &w).unwrap();
        let (y, arg) = forward(&s, &f, &c, &nb, &w);
        for (a, b) in y.iter().zip(reference(&s, &f, &c, &nb, &w)) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
        // the loss sum(gy * y): its derivative in one f value, by central differences
        let gy = values(y.len(), 7);
        let g = backward(&s, &f, &c, &nb, &w, &arg, &gy);
        let loss = |f: &[f32]| -> f64 {
            reference(&s, f, &c, &nb, &w).iter().zip(&gy).map(|(a, b)| (*a as f64) * (*b as f64)).sum()
        };
        let mut checked = 0;
        for i in 0..f.len() {
            let eps = 1e-3;
            let (mut up, mut down) = (f.clone(), f.clone());
            up[i] += eps;
            down[i] -= eps;
            let numeric = (loss(&up) - loss(&down)) / (2.0 * eps as f64);
            if numeric.abs() > 1e-3 {
                checked += 1;
            }
            assert!((numeric - g.f[i] as f64).abs() < 2e-2, "df[{i}]: {numeric} vs {}", g.f[i]);
        }
        assert!(checked > 5, "the gradient must reach the points ({checked} nonzero)");
    }

    #[test]
    fn the_fixed_width_kernels_compute_what_the_matrix_products_do() {
        for ((d0, d1, d2), shared) in [((16, 16, 32), false), ((32, 32, 64), false), ((16, 16, 32), true)] {
            let s = Shape { b: 2, n: 20, m: 6, k: 5, shared, d0, d1, d2 };
            let (f, c) = (values(s.b * s.n * d0, 1), values(s.b * s.m * d0, 2));
            let nb_b = if shared { 1 } else { s.b };
            let nb: Vec<i64> = (0..nb_b * s.m * s.k).map(|i| ((i * 7) % s.n) as i64).collect();
            let (w1, b1, w2, b2) = (values(d1 * d0, 3), values(d1, 4), values(d2 * d1, 5), values(d2, 6));
            let w = Weights { w1: &w1, b1: &b1, w2: &w2, b2: &b2 };
            let (y, arg) = fast(|| match d0 {
                16 => fixed::forward::<16, 16, 32>(&s, &f, &c, &nb, &w),
                _ => fixed::forward::<32, 32, 64>(&s, &f, &c, &nb, &w),
            });
            let (want_y, want_arg) = forward_impl(&s, &f, &c, &nb, &w);
            assert_eq!(arg, want_arg);
            let close = |a: &[f32], b: &[f32], what: &str| {
                assert_eq!(a.len(), b.len());
                for (x, y) in a.iter().zip(b) {
                    assert!((x - y).abs() <= 1e-4 * (1.0 + y.abs()), "{what}: {x} vs {y}");
                }
            };
            close(&y, &want_y, "y");
            let gy = values(y.len(), 7);
            let g = fast(|| match d0 {
                16 => fixed::backward::<16, 16, 32>(&s, &f, &c, &nb, &w, &arg, &gy),
                _ => fixed::backward::<32, 32, 64>(&s, &f, &c, &nb, &w, &arg, &gy),
            });
            let want = backward_impl(&s, &f, &c, &nb, &w, &arg, &gy);
            for (got, want, what) in [(&g.f, &want.f, "f"), (&g.c, &want.c, "c"), (&g.w1, &want.w1, "w1")] {
                assert!(want.iter().any(|v| v.abs() > 1e-3), "{what} must not be all zero");
                close(got, want, what);
            }
            close(&g.b1, &want.b1, "b1");
            close(&g.w2, &want.w2, "w2");
            close(&g.b2, &want.b2, "b2");
        }
    }

    #[test]
    fn bad_indices_and_lengths_are_errors() {
        let s = Shape { b: 1, n: 3, m: 1, k: 2, shared: false, d0: 1, d1: 1, d2: 1 };
        let one = [0.5f32];
        let w = Weights { w1: &one, b1: &one, w2: &one, b2: &one };
        assert!(s.check(&[0.0; 3], &[0.0], &[0, 3], &w).unwrap_err().contains("outside [0, 3)"));
        assert!(s.check(&[0.0; 2], &[0.0], &[0, 1], &w).unwrap_err().contains("f has 2 values"));
        assert!(s.check(&[0.0; 3], &[0.0], &[0, 2], &w).is_ok());
    }
}
