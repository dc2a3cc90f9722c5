//! Upper/bottom labels, the paper's pipeline (SPEC §3).
//!
//! * t = 0: cloth mask → polygon fitted to its outline in the table plane → fold segment
//!   from the projected pick and place → upper = polygon part on the pick side (it holds
//!   the pick and not the place), bottom = cloth − upper ([`InitialSegmentation`]).
//! * Afterwards: an ideal tracker follows particle identity through the id buffer
//!   ([`tracked_masks`], and the per-particle labels used by the point cloud), and
//!   [`LabelNoiseModel`] stands for tracker errors near the upper/bottom boundary.
//! * Without semantics: [`split_by_fold_line`].

use rand::Rng;

use super::cloud::CloudPoint;
use super::polygon::{fit_polygon, PolygonFitOptions};
#[cfg(test)]
use super::raster::{Frame, Surface};
#[cfg(test)]
use super::Camera;
use super::CameraError;
use crate::math::point_in_polygon;
use crate::math::{dot2, sub2, V2};

/// Label of the half that gets folded.
pub const UPPER: u8 = 1;
/// Label of the half that stays.
pub const BOTTOM: u8 = 0;

/// The fold line in the table plane: the perpendicular bisector of pick and place.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FoldLine {
    /// Midpoint of pick and place (xy).
    pub origin: [f32; 2],
    /// Unit normal pointing to the pick side.
    pub normal: [f32; 2],
}

impl FoldLine {
    /// From pick and place positions, projected onto the table plane (z is ignored).
    pub fn from_pick_place(pick: [f32; 3], place: [f32; 3]) -> Result<Self, CameraError> {
        if !(pick.iter().chain(place.iter()).all(|v| v.is_finite())) {
            return Err(CameraError::InvalidInput { field: "pick/place", reason: "must be finite".to_string() });
        }
        let d = [pick[0] - place[0], pick[1] - place[1]];
        let len = dot2(d, d).sqrt();
        if len < 1e-6 {
            return Err(CameraError::InvalidInput {
                field: "place",
                reason: "projected pick and place must be at least 1e-6 m apart".to_string(),
            });
        }
        Ok(Self { origin: [0.5 * (pick[0] + place[0]), 0.5 * (pick[1] + place[1])], normal: [d[0] / len, d[1] / len] })
    }

    /// Signed distance in the table plane, positive on the pick side.
    pub fn signed_distance(&self, p: [f32; 2]) -> f32 {
        dot2(sub2(p, self.origin), self.normal)
    }

    /// Unit direction along the line.
    pub fn direction(&self) -> [f32; 2] {
        [-self.normal[1], self.normal[0]]
    }
}

/// Labels points by the fold line alone (1 strictly on the pick side, else 0): what a
/// representation without semantics can do.
#[cfg(test)] // the Perceiver splits by FoldLine::signed_distance itself
pub(crate) fn split_by_fold_line(points: &[[f32; 3]], pick: [f32; 3], place: [f32; 3]) -> Result<Vec<i8>, CameraError> {
    let line = FoldLine::from_pick_place(pick, place)?;
    Ok(points.iter().map(|p| i8::from(line.signed_distance([p[0], p[1]]) > 0.0)).collect())
}

/// Pixel masks of one view (row-major, like [`Frame`]).
#[cfg(test)] // only the tests use it: the Perceiver labels particles, not pixels
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Masks {
    /// Cloth pixels of the upper half.
    pub upper: Vec<bool>,
    /// Cloth pixels of the bottom half (cloth − upper).
    pub bottom: Vec<bool>,
}

/// The t = 0 segmentation: fitted polygon, fold line and segment.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct InitialSegmentation {
    /// Cloth outline in the table plane, counter-clockwise.
    pub polygon: Vec<[f32; 2]>,
    /// Perpendicular bisector of pick and place.
    pub fold_line: FoldLine,
    /// Where the fold line crosses the polygon (outermost crossings), if it does.
    pub fold_segment: Option<[[f32; 2]; 2]>,
    /// Points this close outside the polygon still count as inside (metres).
    pub tolerance: f32,
}

impl InitialSegmentation {
    /// Fits the t = 0 segmentation to the cloth points' table-plane coordinates
    /// (`vertices` = 4 for rectangles, 7 for pants). Tolerance is two fit cells.
    pub fn fit(
        cloth_xy: &[[f32; 2]],
        pick: [f32; 3],
        place: [f32; 3],
        vertices: usize,
        opts: &PolygonFitOptions,
    ) -> Result<Self, CameraError> {
        let fold_line = FoldLine::from_pick_place(pick, place)?;
        let polygon = fit_polygon(cloth_xy, vertices, opts)?;
        let fold_segment = chord(&polygon, &fold_line);
        Ok(Self { polygon, fold_line, fold_segment, tolerance: 2.0 * opts.cell })
    }

    /// Label of a table-plane point: upper if inside the polygon (within tolerance) on the pick side.
    pub fn label(&self, p: [f32; 2]) -> u8 {
        let on_cloth = point_in_polygon(p, &self.polygon, self.tolerance);
        if on_cloth && self.fold_line.signed_distance(p) > 0.0 {
            UPPER
        } else {
            BOTTOM
        }
    }

    /// Labels of 3-D positions (e.g. the particles' rest layout: the tracker's initial labels).
    pub fn label_positions(&self, positions: &[[f32; 3]]) -> Vec<u8> {
        positions.iter().map(|p| self.label([p[0], p[1]])).collect()
    }

    /// Sets each cloud point's label from its table-plane position.
    pub fn label_points(&self, points: &mut [CloudPoint]) {
        for p in points {
            p.label = self.label([p.position[0], p.position[1]]) as i8;
        }
    }

    /// Upper and bottom masks of a view at t = 0 (cloth pixels back-projected onto the table plane).
    #[cfg(test)]
    pub(crate) fn pixel_masks(&self, camera: &Camera, frame: &Frame) -> Result<Masks, CameraError> {
        let pose = camera.pose()?;
        check_frame(camera, frame)?;
        let w = frame.width as usize;
        let mut upper = vec![false; frame.surface.len()];
        let mut bottom = vec![false; frame.surface.len()];
        for (i, s) in frame.surface.iter().enumerate() {
            if *s == Surface::Cloth {
                let p = camera.backproject(&pose, (i % w) as u32, (i / w) as u32, frame.depth[i]);
                let up = self.label([p[0], p[1]]) == UPPER;
                upper[i] = up;
                bottom[i] = !up;
            }
        }
        Ok(Masks { upper, bottom })
    }
}

#[cfg(test)]
fn check_frame(camera: &Camera, frame: &Frame) -> Result<(), CameraError> {
    let k = camera.intrinsics;
    if frame.width != k.width || frame.height != k.height || frame.surface.len() != k.pixel_count() {
        return Err(CameraError::InvalidInput {
            field: "frame",
            reason: format!(
                "{}x{} frame does not match the {}x{} camera",
                frame.width, frame.height, k.width, k.height
            ),
        });
    }
    Ok(())
}

/// Outermost crossings of `line` with the polygon's edges.
fn chord(poly: &[V2], line: &FoldLine) -> Option<[V2; 2]> {
    let dir = line.direction();
    let n = poly.len();
    let mut ts: Vec<f32> = Vec::new();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let (da, db) = (line.signed_distance(a), line.signed_distance(b));
        if (da > 0.0) != (db > 0.0) {
            let u = da / (da - db);
            let x = [a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1])];
            ts.push(dot2(sub2(x, line.origin), dir));
        }
    }
    let lo = ts.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = ts.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    if ts.len() < 2 {
        return None;
    }
    let at = |t: f32| [line.origin[0] + t * dir[0], line.origin[1] + t * dir[1]];
    Some([at(lo), at(hi)])
}

/// Ideal tracker: each cloth pixel takes the label of the particle it sees.
#[cfg(test)] // only the tests use it: the Perceiver labels particles, not pixels
pub(crate) fn tracked_masks(frame: &Frame, particle_labels: &[u8]) -> Result<Masks, CameraError> {
    let n = frame.surface.len();
    let mut upper = vec![false; n];
    let mut bottom = vec![false; n];
    for i in 0..n {
        if frame.surface[i] != Surface::Cloth {
            continue;
        }
        let pid = frame.particle[i];
        let Some(&l) = particle_labels.get(pid as usize) else {
            return Err(CameraError::InvalidInput {
                field: "particle_labels",
                reason: format!("no label for particle {pid} ({} labels)", particle_labels.len()),
            });
        };
        upper[i] = l == UPPER;
        bottom[i] = l != UPPER;
    }
    Ok(Masks { upper, bottom })
}

/// Tracker error model: every particle within `boundary_distance` of the upper/bottom
/// boundary in the rest layout flips its label with probability `flip_probability`,
/// independently per sample (per observation).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LabelNoise {
    /// Band half-width around the boundary (metres, >= 0).
    pub boundary_distance: f32,
    /// Flip probability inside the band, in [0, 1].
    pub flip_probability: f32,
}

/// [`LabelNoise`] bound to a cloth: the particles in the band are found once.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelNoiseModel {
    labels: Vec<u8>,
    candidates: Vec<u32>,
    flip_probability: f32,
}

impl LabelNoiseModel {
    /// Precomputes the band. A particle's distance to the boundary is half the table-plane
    /// distance to the nearest rest particle of the other label (the boundary lies between).
    pub fn new(rest_positions: &[[f32; 3]], labels: &[u8], noise: LabelNoise) -> Result<Self, CameraError> {
        if rest_positions.len() != labels.len() {
            return Err(CameraError::InvalidInput {
                field: "labels",
                reason: format!("length {} must equal rest_positions length {}", labels.len(), rest_positions.len()),
            });
        }
        if !(noise.boundary_distance.is_finite() && noise.boundary_distance >= 0.0) {
            return Err(CameraError::InvalidOption {
                field: "boundary_distance",
                reason: format!("must be finite and >= 0, got {}", noise.boundary_distance),
            });
        }
        if !(0.0..=1.0).contains(&noise.flip_probability) {
            return Err(CameraError::InvalidOption {
                field: "flip_probability",
                reason: format!("must be in [0, 1], got {}", noise.flip_probability),
            });
        }
        let upper: Vec<V2> =
            rest_positions.iter().zip(labels).filter(|(_, &l)| l == UPPER).map(|(p, _)| [p[0], p[1]]).collect();
        let bottom: Vec<V2> =
            rest_positions.iter().zip(labels).filter(|(_, &l)| l != UPPER).map(|(p, _)| [p[0], p[1]]).collect();
        let limit2 = (2.0 * noise.boundary_distance).powi(2);
        let candidates = rest_positions
            .iter()
            .zip(labels)
            .enumerate()
            .filter(|(_, (p, &l))| {
                let others = if l == UPPER { &bottom } else { &upper };
                let q = [p[0], p[1]];
                others.iter().any(|o| dot2(sub2(*o, q), sub2(*o, q)) <= limit2)
            })
            .map(|(i, _)| i as u32)
            .collect();
        Ok(Self { labels: labels.to_vec(), candidates, flip_probability: noise.flip_probability })
    }

    /// Particles inside the band (sorted).
    #[cfg(test)]
    pub(crate) fn candidates(&self) -> &[u32] {
        &self.candidates
    }

    /// One noisy draw of the per-particle labels (one rng draw per band particle, in order).
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> Vec<u8> {
        let mut out = self.labels.clone();
        for &i in &self.candidates {
            if rng.random::<f32>() < self.flip_probability {
                out[i as usize] = if out[i as usize] == UPPER { BOTTOM } else { UPPER };
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::super::iou::fold_iou_from_cloud;
    use super::super::raster::{render, RenderOptions};
    use super::super::test_util::{flat_cloth, folded_cloth};
    use super::*;
    use crate::PerceptionConfig;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    const PICK: [f32; 3] = [-0.1, 0.1, 0.0];
    const PLACE: [f32; 3] = [-0.1, -0.1, 0.0];

    #[test]
    fn labels_at_t0_match_the_geometric_split() {
        let cloth = flat_cloth();
        let cams = Camera::default_pair();
        let dense = PerceptionConfig { voxel_size: 0.0, outlier_min_neighbours: 0, ..Default::default() };
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let pts = cloth.capture(&cams, false, &dense, &mut rng).unwrap();
        let xy: Vec<[f32; 2]> = pts.iter().map(|p| [p.position[0], p.position[1]]).collect();
        let seg = InitialSegmentation::fit(&xy, PICK, PLACE, 4, &PolygonFitOptions::default()).unwrap();
        // The polygon is the cloth square.
        for corner in [[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]] {
            let e = seg
                .polygon
                .iter()
                .map(|v| dot2(sub2(*v, corner), sub2(*v, corner)).sqrt())
                .fold(f32::INFINITY, f32::min);
            assert!(e < 0.01, "corner {corner:?}: {e}");
        }
        // The fold segment runs along y = 0 across the cloth.
        let [a, b] = seg.fold_segment.unwrap();
        let (l, r) = if a[0] < b[0] { (a, b) } else { (b, a) };
        assert!(
            (l[0] + 0.1).abs() < 0.01 && (r[0] - 0.1).abs() < 0.01 && l[1].abs() < 1e-6 && r[1].abs() < 1e-6,
            "{l:?} {r:?}"
        );
        // Particle labels from the segmentation equal the geometric split, all 625.
        let labels = seg.label_positions(&cloth.positions);
        assert_eq!(labels, cloth.labels);
        // Pixel masks agree with the ideal tracker except along the fold line.
        for cam in &cams {
            let f = render(cam, &cloth.scene(None), &RenderOptions { rgb: false, ..Default::default() }).unwrap();
            let m0 = seg.pixel_masks(cam, &f).unwrap();
            let m1 = tracked_masks(&f, &cloth.labels).unwrap();
            let cloth_px = f.cloth_mask().iter().filter(|v| **v).count();
            let disagree = m0.upper.iter().zip(&m1.upper).filter(|(a, b)| a != b).count();
            assert!((disagree as f32) < 0.03 * cloth_px as f32, "{disagree} of {cloth_px}");
            assert!(m0.upper.iter().zip(&m0.bottom).all(|(u, b)| !(*u && *b)));
        }
    }

    #[test]
    fn fold_line_split_and_iou_of_a_folded_cloud() {
        let cloth = folded_cloth();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let pts = cloth.capture(&Camera::default_pair(), true, &PerceptionConfig::default(), &mut rng).unwrap();
        // After the fold, every visible point lies on the place side: the semantics-free
        // split labels nothing upper, while tracked labels still see the upper layer.
        let positions: Vec<[f32; 3]> = pts.iter().map(|p| p.position).collect();
        let split = split_by_fold_line(&positions, PICK, PLACE).unwrap();
        let split_upper = split.iter().filter(|&&l| l == 1).count();
        let tracked_upper = pts.iter().filter(|p| p.label == 1).count();
        assert!(split_upper * 50 < pts.len(), "{split_upper}");
        // (The rest is bottom seen along the hinge row and under the folded layer's edges.)
        assert!(tracked_upper * 10 > pts.len() * 7, "{tracked_upper} of {}", pts.len());
        // IoU of the folded layer against the bottom half's rest layout.
        let flat = flat_cloth();
        let reference: Vec<[f32; 2]> =
            flat.positions.iter().zip(&flat.labels).filter(|(_, &l)| l == 0).map(|(p, _)| [p[0], p[1]]).collect();
        let iou = fold_iou_from_cloud(&pts, &reference, 0.01).unwrap();
        println!("folded cloud IoU estimate: {iou:.3}");
        assert!(iou > 0.8, "{iou}");
        assert!(split_by_fold_line(&positions, PICK, PICK).is_err());
    }

    #[test]
    fn label_noise_flips_only_near_the_boundary_and_is_seeded() {
        let cloth = flat_cloth();
        let noise = LabelNoise { boundary_distance: 0.02, flip_probability: 1.0 };
        let model = LabelNoiseModel::new(&cloth.positions, &cloth.labels, noise).unwrap();
        // Rows 9..=16 lie within 2 cm of the boundary at y = 1/2 spacing: 8 rows of 25.
        assert_eq!(model.candidates().len(), 200);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let all = model.sample(&mut rng);
        let flipped = all.iter().zip(&cloth.labels).filter(|(a, b)| a != b).count();
        assert_eq!(flipped, 200);
        let half = LabelNoiseModel::new(&cloth.positions, &cloth.labels, LabelNoise { flip_probability: 0.5, ..noise })
            .unwrap();
        let a = half.sample(&mut ChaCha8Rng::seed_from_u64(9));
        let b = half.sample(&mut ChaCha8Rng::seed_from_u64(9));
        assert_eq!(a, b);
        let n = a.iter().zip(&cloth.labels).filter(|(x, y)| x != y).count();
        assert!((60..=140).contains(&n), "{n}");
        assert!(LabelNoiseModel::new(&cloth.positions, &cloth.labels, LabelNoise { flip_probability: 1.5, ..noise })
            .is_err());
    }
}
