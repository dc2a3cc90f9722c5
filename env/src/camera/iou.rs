//! Occupancy IoU in the table plane: how well the folded (upper) layer covers a reference
//! (the bottom half's rest outline), the fold-quality estimate a labelled cloud allows. The
//! kernel is the ground-truth metric's ([`crate::fold_iou`]); this adds the checks of a camera
//! input.

#[cfg(test)]
use super::cloud::CloudPoint;
use super::CameraError;
use crate::metric::OccupancyGrid;

/// Largest occupancy grid side accepted (cells), against accidental huge allocations.
const MAX_SIDE: usize = 8192;

/// IoU of the cells occupied by `upper_xy` and by `bottom_reference_xy`, on a `cell`-sized grid
/// over their joint bounding box. 0 when both are empty.
///
/// Cell `i` covers `[min + i*cell, min + (i+1)*cell)`; the grid has `floor(span/cell) + 1`
/// cells per axis and indices are clamped, so a span that is an exact multiple of `cell`
/// (a point on the far edge) cannot index past the grid.
pub fn estimate_fold_iou(
    upper_xy: &[[f32; 2]],
    bottom_reference_xy: &[[f32; 2]],
    cell: f32,
) -> Result<f32, CameraError> {
    if !(cell.is_finite() && cell > 0.0) {
        return Err(CameraError::InvalidOption {
            field: "cell",
            reason: format!("must be finite and > 0, got {cell}"),
        });
    }
    for (field, pts) in [("upper_xy", upper_xy), ("bottom_reference_xy", bottom_reference_xy)] {
        if pts.iter().any(|p| !(p[0].is_finite() && p[1].is_finite())) {
            return Err(CameraError::InvalidInput { field, reason: "points must be finite".to_string() });
        }
    }
    if upper_xy.is_empty() && bottom_reference_xy.is_empty() {
        return Ok(0.0);
    }
    let grid = OccupancyGrid::over(upper_xy, bottom_reference_xy, cell);
    let [nx, ny] = grid.dims;
    if nx > MAX_SIDE || ny > MAX_SIDE {
        return Err(CameraError::InvalidOption {
            field: "cell",
            reason: format!("grid {nx}x{ny} exceeds {MAX_SIDE} cells per side"),
        });
    }
    Ok(grid.iou(upper_xy, bottom_reference_xy))
}

/// [`estimate_fold_iou`] of a labelled cloud's upper points (label 1) against a reference (for
/// tests; the Perceiver estimates from its padded cloud).
#[cfg(test)]
pub(crate) fn fold_iou_from_cloud(
    points: &[CloudPoint],
    bottom_reference_xy: &[[f32; 2]],
    cell: f32,
) -> Result<f32, CameraError> {
    let upper: Vec<[f32; 2]> = points.iter().filter(|p| p.label == 1).map(|p| [p.position[0], p.position[1]]).collect();
    estimate_fold_iou(&upper, bottom_reference_xy, cell)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(x0: f32, y0: f32, n: usize, h: f32) -> Vec<[f32; 2]> {
        (0..n * n).map(|k| [x0 + (k % n) as f32 * h, y0 + (k / n) as f32 * h]).collect()
    }

    #[test]
    fn identical_disjoint_and_half_overlap() {
        let a = grid(0.0, 0.0, 20, 0.005); // 0.1 m square, 2 points per 1 cm cell
        assert!((estimate_fold_iou(&a, &a, 0.01).unwrap() - 1.0).abs() < 1e-6);
        let far = grid(1.0, 1.0, 20, 0.005);
        assert_eq!(estimate_fold_iou(&a, &far, 0.01).unwrap(), 0.0);
        let shifted = grid(0.05, 0.0, 20, 0.005);
        let iou = estimate_fold_iou(&a, &shifted, 0.01).unwrap();
        assert!((iou - 1.0 / 3.0).abs() < 0.02, "{iou}");
        assert_eq!(estimate_fold_iou(&[], &[], 0.01).unwrap(), 0.0);
        assert!(estimate_fold_iou(&a, &a, 0.0).is_err());
    }

    #[test]
    fn span_exact_multiple_of_cell_does_not_overflow() {
        // Span 0.1 = 10 cells exactly: the far point falls in an 11th cell, not past the grid.
        let a = [[0.0, 0.0], [0.1, 0.1]];
        let b = [[0.1, 0.1]];
        let iou = estimate_fold_iou(&a, &b, 0.01).unwrap();
        assert!((iou - 0.5).abs() < 1e-6, "{iou}");
        let c = [[0.0, 0.0], [0.25, 0.0]];
        assert!((estimate_fold_iou(&c, &c, 0.05).unwrap() - 1.0).abs() < 1e-6);
    }
}
