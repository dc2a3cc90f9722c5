//! Fused kernels of `halffold.nn`'s PointNet++ training on a CPU (`halffold.nn.pointnet`): the
//! parts of a training step where eager torch spends its time building (B, M, k, C) tensors of
//! every neighbour in memory. Each kernel is single-threaded and runs in a fixed order, so every
//! run gives the same bits: training makes one call per shard, the shards in parallel, with the
//! GIL released. Planning (no gradient) keeps eager torch.

mod ball_mlp;
mod ball_mlp_fixed;
mod interpolate;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// Adds the kernels to `halffold._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(ball_mlp::ball_mlp_forward, m)?)?;
    m.add_function(wrap_pyfunction!(ball_mlp::ball_mlp_backward, m)?)?;
    m.add_function(wrap_pyfunction!(interpolate::interpolate_forward, m)?)?;
    m.add_function(wrap_pyfunction!(interpolate::interpolate_backward, m)?)?;
    Ok(())
}

type In3<'py> = numpy::PyReadonlyArray3<'py, f32>;

/// Sample `b`'s rows of a (B or 1, M, k) neighbour table of `rows` = M k indices: one table
/// (batch 1) may serve every sample.
fn sample_rows(table: &[i64], shared: bool, b: usize, rows: usize) -> &[i64] {
    &table[(if shared { 0 } else { b }) * rows..][..rows]
}

/// Each input's length against the shape's (`(name, got, want)`): the first mismatch as an error
/// naming the kernel, the input and the shape.
fn check_lengths(kernel: &str, shape: &impl std::fmt::Debug, lengths: &[(&str, usize, usize)]) -> Result<(), String> {
    match lengths.iter().find(|(_, got, want)| got != want) {
        Some((name, got, want)) => Err(format!("{kernel}: {name} has {got} values, expected {want} ({shape:?})")),
        None => Ok(()),
    }
}

/// A neighbour index outside [0, n) as an error naming the kernel.
fn check_indices(kernel: &str, idx: &[i64], n: usize) -> Result<(), String> {
    match idx.iter().find(|&&i| i < 0 || i as usize >= n) {
        Some(bad) => Err(format!("{kernel}: neighbour index {bad} outside [0, {n})")),
        None => Ok(()),
    }
}

/// An array's values, which must be C-contiguous (`name` says which, in the error).
fn slice<'a, T: numpy::Element, D: numpy::ndarray::Dimension>(
    a: &'a numpy::PyReadonlyArray<'_, T, D>,
    name: &str,
) -> PyResult<&'a [T]> {
    a.as_slice().map_err(|_| PyValueError::new_err(format!("{name} must be C-contiguous")))
}

/// Runs `f` compiled for AVX2 where the CPU has it (a kernel's `#[inline(always)]` body
/// is compiled into it).
#[inline(always)]
pub(super) fn fast<T>(f: impl FnOnce() -> T) -> T {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        #[target_feature(enable = "avx2")]
        unsafe fn avx2<T>(f: impl FnOnce() -> T) -> T {
            f()
        }
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { avx2(f) };
    }
    f()
}

/// Runs a kernel with the GIL released; a panic becomes `halffold.InternalError`.
fn run<T: Send>(py: Python<'_>, f: impl Send + FnOnce() -> T) -> PyResult<T> {
    crate::errors::enter(py, move || Ok::<T, crate::errors::PyHalfFoldErr>(f())).map_err(Into::into)
}
