//! The fold metrics on hand-made point sets.

use halffold_env::{fold_iou, fold_iou_area, FOLD_IOU_CELL};

const SPACING: f32 = 0.2 / 24.0;

/// The bottom half of the default square: rows y <= 0.
fn bottom() -> Vec<[f32; 3]> {
    let mut pts = Vec::new();
    for i in 0..25 {
        for j in 0..13 {
            pts.push([-0.1 + i as f32 * SPACING, -0.1 + j as f32 * SPACING, 0.0]);
        }
    }
    pts
}

fn shifted(points: &[[f32; 3]], dx: f32, dy: f32) -> Vec<[f32; 3]> {
    points.iter().map(|p| [p[0] + dx, p[1] + dy, p[2] + 0.0075]).collect()
}

#[test]
fn flat_cloth_scores_low() {
    let upper: Vec<_> = bottom().iter().map(|p| [p[0], -p[1] + SPACING, 0.0]).filter(|p| p[1] > 0.0).collect();
    let iou = fold_iou(&upper, &bottom(), FOLD_IOU_CELL);
    assert!(iou < 0.1, "{iou}");
    assert!(fold_iou_area(&upper, &bottom(), 0.71 * SPACING, 0.001) < 0.1);
}

#[test]
fn perfect_mirror_scores_one() {
    let b = bottom();
    let upper = shifted(&b, 0.0, 0.0);
    assert_eq!(fold_iou(&upper, &b, FOLD_IOU_CELL), 1.0);
    let area = fold_iou_area(&upper, &b, 0.71 * SPACING, 0.001);
    assert!(area >= 0.95, "{area}");
}

#[test]
fn shifted_mirror_keeps_most_of_its_area_score() {
    let b = bottom();
    let upper = shifted(&b, 0.003, 0.0);
    let area = fold_iou_area(&upper, &b, 0.71 * SPACING, 0.001);
    assert!(area >= 0.85, "area IoU {area}");
    assert!(area < 1.0);
}

#[test]
fn half_covered_scores_about_a_half() {
    let b = bottom();
    // The upper half covers only the left half of the bottom.
    let upper: Vec<_> = shifted(&b, 0.0, 0.0).into_iter().filter(|p| p[0] < 0.0).collect();
    let area = fold_iou_area(&upper, &b, 0.71 * SPACING, 0.001);
    assert!((area - 0.5).abs() < 0.05, "{area}");
    let occupancy = fold_iou(&upper, &b, FOLD_IOU_CELL);
    assert!((occupancy - 0.5).abs() < 0.1, "{occupancy}");
}

#[test]
fn a_span_that_is_a_multiple_of_the_cell_does_not_overflow() {
    let a = [[0.0, 0.0, 0.0], [0.05, 0.05, 0.0]];
    assert_eq!(fold_iou(&a, &a, 0.01), 1.0);
}
