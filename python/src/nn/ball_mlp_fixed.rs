//! [`super::ball_mlp`] for widths known at compile time (the `small` size's 16-16-32 and 32-32-64):
//! one neighbour at a time through both layers, its vectors in registers, instead of one sample's
//! balls at a time through matrix products. At these widths a matrix product's packing and edges
//! cost more than its arithmetic; with the widths fixed, the compiler keeps each row's
//! activations in vector registers and the weights in the L1 cache. The backward pass routes the
//! max's gradient to the rows that won it alone (a k-th of the channels per row), never through
//! the mostly zero dense gradient.

use numpy::ndarray::linalg::general_mat_mul;

use super::ball_mlp::{first_relu_back, relu, take_max, view, view_mut, Grads, Shape, Weights};

/// A (rows, cols) row-major matrix as `rows` arrays of `cols`.
fn rows<const R: usize, const C: usize>(w: &[f32]) -> Box<[[f32; C]; R]> {
    let v: Vec<[f32; C]> = w.chunks_exact(C).map(|r| r.try_into().expect("C values")).collect();
    v.into_boxed_slice().try_into().expect("R rows")
}

/// A (rows, cols) row-major matrix transposed: `cols` arrays of `rows`.
fn columns<const R: usize, const C: usize>(w: &[f32]) -> Box<[[f32; R]; C]> {
    let v: Vec<[f32; R]> = (0..C).map(|i| std::array::from_fn(|o| w[o * C + i])).collect();
    v.into_boxed_slice().try_into().expect("C columns")
}

/// `b + W x` with W given by its columns `wt` (I of O values).
#[inline(always)]
fn affine<const I: usize, const O: usize>(x: &[f32; I], wt: &[[f32; O]; I], b: &[f32; O]) -> [f32; O] {
    let mut h = *b;
    for (xi, col) in x.iter().zip(wt) {
        for (hv, wv) in h.iter_mut().zip(col) {
            *hv += xi * wv;
        }
    }
    h
}

/// One neighbour's first two layers: x = relu(f_p + c_m), h = relu(W1 x + b1).
#[inline(always)]
fn layers<const D0: usize, const D1: usize>(
    fp: &[f32],
    cm: &[f32; D0],
    w1t: &[[f32; D1]; D0],
    b1: &[f32; D1],
) -> ([f32; D0], [f32; D1]) {
    let fp: &[f32; D0] = fp.try_into().expect("d0 values");
    let x: [f32; D0] = std::array::from_fn(|i| relu(fp[i] + cm[i]));
    let mut h = affine(&x, w1t, b1);
    for v in h.iter_mut() {
        *v = relu(*v);
    }
    (x, h)
}

/// The `at`-th run of D values of `x`.
fn fixed<T, const D: usize>(x: &[T], at: usize) -> &[T; D] {
    x[at * D..][..D].try_into().expect("D values")
}

/// [`super::ball_mlp::forward`] at widths D0 -> D1 -> D2.
#[inline(always)]
pub fn forward<const D0: usize, const D1: usize, const D2: usize>(
    s: &Shape,
    f: &[f32],
    c: &[f32],
    nb: &[i64],
    w: &Weights<'_>,
) -> (Vec<f32>, Vec<u8>) {
    let (w1t, w2t) = (columns::<D1, D0>(w.w1), columns::<D2, D1>(w.w2));
    let (b1, b2) = (fixed::<_, D1>(w.b1, 0), fixed::<_, D2>(w.b2, 0));
    let mut y = vec![0.0f32; s.b * s.m * D2];
    let mut arg = vec![0u8; s.b * s.m * D2];
    for b in 0..s.b {
        let fb = &f[b * s.n * D0..][..s.n * D0];
        for (m, balls) in s.balls(nb, b).chunks_exact(s.k).enumerate() {
            let cm = fixed::<_, D0>(c, b * s.m + m);
            let (mut ym, mut am) = ([0.0f32; D2], [0u8; D2]);
            for (j, &p) in balls.iter().enumerate() {
                let (_, h) = layers(&fb[p as usize * D0..][..D0], cm, &w1t, b1);
                let o = affine(&h, &w2t, b2);
                if j == 0 {
                    ym = o;
                } else {
                    take_max(&mut ym, &mut am, &o, j);
                }
            }
            let at = (b * s.m + m) * D2;
            y[at..at + D2].copy_from_slice(&ym);
            arg[at..at + D2].copy_from_slice(&am);
        }
    }
    (y, arg)
}

/// [`super::ball_mlp::backward`] at widths D0 -> D1 -> D2.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn backward<const D0: usize, const D1: usize, const D2: usize>(
    s: &Shape,
    f: &[f32],
    c: &[f32],
    nb: &[i64],
    w: &Weights<'_>,
    arg: &[u8],
    gy: &[f32],
) -> Grads {
    let (w1t, w1, w2) = (columns::<D1, D0>(w.w1), rows::<D1, D0>(w.w1), rows::<D2, D1>(w.w2));
    let b1 = fixed::<_, D1>(w.b1, 0);
    let mut dw2 = Box::new([[0.0f32; D1]; D2]);
    let (mut db1, mut db2) = ([0.0f32; D1], [0.0f32; D2]);
    let mut gf = vec![0.0f32; s.b * s.n * D0];
    let mut gc = vec![0.0f32; s.b * s.m * D0];
    // the channels whose max each neighbour won, grouped by neighbour (a counting sort per ball)
    let (mut first, mut next, mut won) = (vec![0usize; s.k + 1], vec![0usize; s.k + 1], [0u8; D2]);
    let (mut xs, mut dhs) = (vec![0.0f32; s.m * s.k * D0], vec![0.0f32; s.m * s.k * D1]);
    // wide rows: the first layer's input gradient as a matrix product too (per row, its D1 lanes
    // broadcast one by one cost more than the product)
    let wide = D0 >= 32;
    let wide_rows = if wide { s.m * s.k } else { 0 };
    let (mut dxs, mut who) = (vec![0.0f32; wide_rows * D0], vec![(0, 0); wide_rows]);
    let mut dw1 = vec![0.0f32; D1 * D0];
    for b in 0..s.b {
        let fb = &f[b * s.n * D0..][..s.n * D0];
        let gfb = &mut gf[b * s.n * D0..][..s.n * D0];
        let mut active = 0;
        for (m, balls) in s.balls(nb, b).chunks_exact(s.k).enumerate() {
            let (cm, gym) = (fixed::<_, D0>(c, b * s.m + m), fixed::<_, D2>(gy, b * s.m + m));
            let am = fixed::<_, D2>(arg, b * s.m + m);
            first.fill(0);
            for &a in am {
                first[a as usize + 1] += 1;
            }
            for j in 0..s.k {
                first[j + 1] += first[j];
            }
            next.copy_from_slice(&first);
            for (ch, &a) in am.iter().enumerate() {
                won[next[a as usize]] = ch as u8;
                next[a as usize] += 1;
            }
            for (acc, &g) in db2.iter_mut().zip(gym) {
                *acc += g;
            }
            let mut gcm = [0.0f32; D0];
            for (j, &p) in balls.iter().enumerate() {
                if first[j] == first[j + 1] {
                    continue; // no channel's max: no gradient reaches this neighbour
                }
                let p = p as usize;
                let (x, h) = layers(&fb[p * D0..][..D0], cm, &w1t, b1);
                let mut dh = [0.0f32; D1];
                // plain index loops over fixed widths: each vectorises in registers
                for &ch in &won[first[j]..first[j + 1]] {
                    let (ch, g) = (ch as usize, gym[ch as usize]);
                    let (acc, wrow) = (&mut dw2[ch], &w2[ch]);
                    for o in 0..D1 {
                        acc[o] += g * h[o];
                    }
                    for o in 0..D1 {
                        dh[o] += g * wrow[o];
                    }
                }
                for o in 0..D1 {
                    dh[o] = if h[o] <= 0.0 { 0.0 } else { dh[o] }; // the second ReLU passes nothing where it was off
                    db1[o] += dh[o];
                }
                // dW1 += dh xᵀ: one matrix product per sample over the rows kept here
                xs[active * D0..][..D0].copy_from_slice(&x);
                dhs[active * D1..][..D1].copy_from_slice(&dh);
                active += 1;
                if wide {
                    who[active - 1] = (p, m);
                    continue; // dx below, one matrix product per sample
                }
                let mut dx = [0.0f32; D0];
                for o in 0..D1 {
                    let (d, wrow) = (dh[o], &w1[o]);
                    for i in 0..D0 {
                        dx[i] += d * wrow[i];
                    }
                }
                first_relu_back(&mut gfb[p * D0..][..D0], &mut gcm, &dx, &x);
            }
            gc[(b * s.m + m) * D0..][..D0].copy_from_slice(&gcm);
        }
        let (dhv, xv) = (view(&dhs[..active * D1], active, D1), view(&xs[..active * D0], active, D0));
        general_mat_mul(1.0, &dhv.t(), &xv, 1.0, &mut view_mut(&mut dw1, D1, D0));
        if wide {
            let mut dxv = view_mut(&mut dxs[..active * D0], active, D0);
            general_mat_mul(1.0, &dhv, &view(w.w1, D1, D0), 0.0, &mut dxv);
            for ((&(p, m), dx), x) in who.iter().zip(dxs.chunks_exact(D0)).zip(xs.chunks_exact(D0)).take(active) {
                first_relu_back(&mut gfb[p * D0..][..D0], &mut gc[(b * s.m + m) * D0..][..D0], dx, x);
            }
        }
    }
    Grads { f: gf, c: gc, w1: dw1, b1: db1.to_vec(), w2: dw2.iter().flatten().copied().collect(), b2: db2.to_vec() }
}
