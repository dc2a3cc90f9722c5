//! Point clouds from rendered views: back-projection of the cloth mask, depth noise,
//! radius outlier removal, voxel downsampling and fixed-size padding for RL.
//!
//! Only what a camera sees enters the cloud, so layers hidden by the fold are absent.
//! Spatial grouping uses sorted cell keys (no hash-map iteration order), so outputs
//! are deterministic for a given input and seed.

use rand::Rng;

use super::raster::{render_into, ClothScene, Frame, RenderOptions, Surface};
use super::{Camera, CameraError};
use crate::math::finite3;

/// Label value of points without a label (and of padding).
pub const UNLABELLED: i8 = -1;

/// One observed point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CloudPoint {
    /// World position (metres).
    pub position: [f32; 3],
    /// Cloth particle the point was seen on (from the id buffer); the ideal tracker's identity.
    pub particle: u32,
    /// 1 = upper, 0 = bottom, [`UNLABELLED`] = unknown.
    pub label: i8,
}

fn check_nonneg(field: &'static str, v: f32) -> Result<(), CameraError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(CameraError::InvalidOption { field, reason: format!("must be finite and >= 0, got {v}") })
    }
}

fn check_positive(field: &'static str, v: f32) -> Result<(), CameraError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(CameraError::InvalidOption { field, reason: format!("must be finite and > 0, got {v}") })
    }
}

/// Standard normal sample (Box–Muller; `rand` alone has no normal distribution).
fn standard_normal<R: Rng + ?Sized>(rng: &mut R) -> f32 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]: ln is finite
    let u2: f64 = rng.random::<f64>();
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

/// The depth noise model: adds Gaussian noise of `std` metres along the pixel ray to the depth of
/// every pixel of `frame` whose surface passes `noisy`, in pixel order (no draws when `std` is 0).
/// A depth that the noise makes non-positive becomes 0, an invalid pixel.
pub fn add_depth_noise<R: Rng + ?Sized>(
    frame: &mut Frame,
    std: f32,
    rng: &mut R,
    noisy: impl Fn(Surface) -> bool,
) -> Result<(), CameraError> {
    check_nonneg("depth_noise_std", std)?;
    if std == 0.0 {
        return Ok(());
    }
    for (d, s) in frame.depth.iter_mut().zip(&frame.surface) {
        if noisy(*s) && d.is_finite() {
            let z = *d + std * standard_normal(rng);
            *d = if z > 0.0 { z } else { 0.0 };
        }
    }
    Ok(())
}

/// Appends the world points of `frame`'s cloth pixels to `out` (their depth as the frame holds
/// it, noisy or not; pixels of depth 0 or infinite are skipped).
///
/// `point_labels[particle]` labels each point (the ideal tracker follows particle
/// identity); `None` leaves points [`UNLABELLED`].
pub fn backproject(
    camera: &Camera,
    frame: &Frame,
    point_labels: Option<&[u8]>,
    out: &mut Vec<CloudPoint>,
) -> Result<(), CameraError> {
    let pose = camera.pose()?;
    let k = camera.intrinsics;
    if frame.width != k.width || frame.height != k.height || frame.depth.len() != k.pixel_count() {
        return Err(CameraError::InvalidInput {
            field: "frame",
            reason: format!(
                "{}x{} frame does not match the {}x{} camera",
                frame.width, frame.height, k.width, k.height
            ),
        });
    }
    let w = k.width as usize;
    for (i, s) in frame.surface.iter().enumerate() {
        if *s != Surface::Cloth {
            continue;
        }
        let z = frame.depth[i];
        if !(z > 0.0 && z.is_finite()) {
            continue;
        }
        let particle = frame.particle[i];
        let label = match point_labels {
            Some(l) => match l.get(particle as usize) {
                Some(&v) => v as i8,
                None => {
                    return Err(CameraError::InvalidInput {
                        field: "point_labels",
                        reason: format!("no label for particle {particle} ({} labels)", l.len()),
                    })
                }
            },
            None => UNLABELLED,
        };
        let position = camera.backproject(&pose, (i % w) as u32, (i / w) as u32, z);
        out.push(CloudPoint { position, particle, label });
    }
    Ok(())
}

/// The observation pipeline of SPEC §3, the one the [`Perceiver`](crate::Perceiver) runs: render
/// every camera, back-project the cloth masks (with depth noise) into one cloud, remove
/// outliers, voxel-downsample. Built from a [`PerceptionConfig`](crate::PerceptionConfig), which
/// validates the ranges.
pub(crate) struct Pipeline<'a> {
    /// The cameras, in order.
    pub cameras: &'a [Camera],
    /// Renderer options.
    pub render: RenderOptions,
    /// Standard deviation of the Gaussian depth noise (metres); 0 draws nothing.
    pub depth_noise_std: f32,
    /// Neighbour radius of the outlier filter (metres).
    pub outlier_radius: f32,
    /// Fewer neighbours than this within `outlier_radius` drop a point; 0 disables the filter.
    pub outlier_min_neighbours: usize,
    /// Voxel side (metres); 0 keeps every point.
    pub voxel_size: f32,
}

impl Pipeline<'_> {
    /// Stage 1: renders every camera into `frames` (one each), adds the depth noise to the cloth
    /// pixels ([`add_depth_noise`]: `rng` draws camera by camera, pixel by pixel) and appends the
    /// back-projected cloth pixels to `out`, labelled by `point_labels[particle]` (`None`:
    /// unlabelled). The frames keep their noisy depth.
    pub fn views<R: Rng + ?Sized>(
        &self,
        scene: &ClothScene<'_>,
        point_labels: Option<&[u8]>,
        rng: &mut R,
        frames: &mut Vec<Frame>,
        out: &mut Vec<CloudPoint>,
    ) -> Result<(), CameraError> {
        frames.resize_with(self.cameras.len(), Frame::default);
        for (cam, frame) in self.cameras.iter().zip(frames.iter_mut()) {
            render_into(cam, scene, &self.render, frame)?;
            add_depth_noise(frame, self.depth_noise_std, rng, |s| s == Surface::Cloth)?;
            backproject(cam, frame, point_labels, out)?;
        }
        Ok(())
    }

    /// Stage 2: the radius outlier filter, when enabled.
    pub fn filter(&self, points: Vec<CloudPoint>) -> Result<Vec<CloudPoint>, CameraError> {
        if self.outlier_min_neighbours > 0 {
            remove_outliers(&points, self.outlier_radius, self.outlier_min_neighbours)
        } else {
            Ok(points)
        }
    }

    /// Stage 3: voxel downsampling, when enabled.
    pub fn downsample(&self, points: Vec<CloudPoint>) -> Result<Vec<CloudPoint>, CameraError> {
        if self.voxel_size > 0.0 {
            voxel_downsample(&points, self.voxel_size)
        } else {
            Ok(points)
        }
    }

    /// The three stages; `points` is a reusable buffer (cleared first).
    pub fn capture<R: Rng + ?Sized>(
        &self,
        scene: &ClothScene<'_>,
        point_labels: Option<&[u8]>,
        rng: &mut R,
        frames: &mut Vec<Frame>,
        mut points: Vec<CloudPoint>,
    ) -> Result<Vec<CloudPoint>, CameraError> {
        points.clear();
        self.views(scene, point_labels, rng, frames, &mut points)?;
        self.downsample(self.filter(points)?)
    }
}

/// Cell key: three 21-bit cell indices packed into a u64 (sorting u64 is much faster than tuples).
type Key = u64;

const KEY_BITS: u32 = 21;
const KEY_OFFSET: i64 = 1 << (KEY_BITS - 1);

fn pack(c: [i64; 3]) -> Key {
    // Clamp so that far-away points share boundary cells instead of wrapping around.
    let f = |v: i64| (v.clamp(-KEY_OFFSET, KEY_OFFSET - 1) + KEY_OFFSET) as u64;
    (f(c[0]) << (2 * KEY_BITS)) | (f(c[1]) << KEY_BITS) | f(c[2])
}

/// Integer cell of a coordinate; saturates instead of overflowing on huge values.
#[inline]
fn cell_of(v: f32, inv_cell: f32) -> i32 {
    (v * inv_cell).floor() as i32
}

fn cell3(p: [f32; 3], inv_cell: f32) -> [i64; 3] {
    [cell_of(p[0], inv_cell) as i64, cell_of(p[1], inv_cell) as i64, cell_of(p[2], inv_cell) as i64]
}

fn key_of(p: [f32; 3], inv_cell: f32) -> Key {
    pack(cell3(p, inv_cell))
}

/// Point indices sorted by cell key, plus the runs of equal keys `(key, start, end)`.
/// Runs of equal cell keys in the sorted order: `(key, start, end)`.
type CellRuns = Vec<(Key, usize, usize)>;

fn sorted_cells(points: &[CloudPoint], cell: f32) -> Result<(Vec<u32>, CellRuns), CameraError> {
    if let Some(i) = points.iter().position(|p| !finite3(p.position)) {
        return Err(CameraError::InvalidInput { field: "points", reason: format!("point {i} is not finite") });
    }
    let inv = 1.0 / cell;
    let mut keyed: Vec<(Key, u32)> =
        points.iter().enumerate().map(|(i, p)| (key_of(p.position, inv), i as u32)).collect();
    keyed.sort_unstable();
    let mut cells = Vec::new();
    let mut start = 0;
    for i in 1..=keyed.len() {
        if i == keyed.len() || keyed[i].0 != keyed[start].0 {
            cells.push((keyed[start].0, start, i));
            start = i;
        }
    }
    Ok((keyed.into_iter().map(|(_, i)| i).collect(), cells))
}

/// Radius outlier removal: keeps points with at least `min_neighbours` other points within
/// `radius`, found through a grid of `radius`-sized cells (27-cell neighbourhood). Order is kept.
pub fn remove_outliers(
    points: &[CloudPoint],
    radius: f32,
    min_neighbours: usize,
) -> Result<Vec<CloudPoint>, CameraError> {
    check_positive("outlier_radius", radius)?;
    if min_neighbours == 0 {
        return Ok(points.to_vec());
    }
    let (order, cells) = sorted_cells(points, radius)?;
    let r2 = radius * radius;
    let mut keep = vec![false; points.len()];
    let mut ranges: Vec<(usize, usize)> = Vec::with_capacity(27);
    let inv = 1.0 / radius;
    for &(_, start, end) in &cells {
        ranges.clear();
        let base = cell3(points[order[start] as usize].position, inv);
        // Own cell first: dense surfaces usually reach the count there and stop early.
        ranges.push((start, end));
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if dx == 0 && dy == 0 && dz == 0 {
                        continue;
                    }
                    let nk = pack([base[0] + dx, base[1] + dy, base[2] + dz]);
                    if let Ok(c) = cells.binary_search_by(|c| c.0.cmp(&nk)) {
                        ranges.push((cells[c].1, cells[c].2));
                    }
                }
            }
        }
        for &pi in &order[start..end] {
            let p = points[pi as usize].position;
            let mut count = 0;
            'search: for &(s, e) in &ranges {
                for &qi in &order[s..e] {
                    if qi == pi {
                        continue;
                    }
                    let q = points[qi as usize].position;
                    let d2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
                    if d2 <= r2 {
                        count += 1;
                        if count >= min_neighbours {
                            break 'search;
                        }
                    }
                }
            }
            keep[pi as usize] = count >= min_neighbours;
        }
    }
    Ok(points.iter().zip(keep).filter(|(_, k)| *k).map(|(p, _)| *p).collect())
}

/// Voxel downsampling: one point per occupied `voxel`-sized cell at its points' centroid,
/// labelled by majority (ties go to upper, the layer on top; unlabelled points do not vote),
/// carrying the particle of the point nearest the centroid. Output is sorted by voxel key.
pub fn voxel_downsample(points: &[CloudPoint], voxel: f32) -> Result<Vec<CloudPoint>, CameraError> {
    check_positive("voxel_size", voxel)?;
    let (order, cells) = sorted_cells(points, voxel)?;
    let mut out = Vec::with_capacity(cells.len());
    for &(_, start, end) in &cells {
        let members = &order[start..end];
        let mut sum = [0.0f64; 3];
        let (mut up, mut bottom) = (0usize, 0usize);
        for &i in members {
            let p = &points[i as usize];
            for (s, &v) in sum.iter_mut().zip(&p.position) {
                *s += v as f64;
            }
            match p.label {
                1 => up += 1,
                0 => bottom += 1,
                _ => {}
            }
        }
        let n = members.len() as f64;
        let c = [(sum[0] / n) as f32, (sum[1] / n) as f32, (sum[2] / n) as f32];
        let mut best = (f32::INFINITY, members[0]);
        for &i in members {
            let p = points[i as usize].position;
            let d2 = (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2);
            if d2 < best.0 {
                best = (d2, i);
            }
        }
        let label = if up == 0 && bottom == 0 {
            UNLABELLED
        } else if up >= bottom {
            1
        } else {
            0
        };
        out.push(CloudPoint { position: c, particle: points[best.1 as usize].particle, label });
    }
    Ok(out)
}

/// A cloud padded (or subsampled) to a fixed number of points, for batched RL observations.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PaddedCloud {
    /// `max_points` positions; padding entries are `[0, 0, 0]`.
    pub points: Vec<[f32; 3]>,
    /// Labels (1 upper, 0 bottom, -1 unlabelled or padding).
    pub labels: Vec<i8>,
    /// Which entries are real points.
    pub valid: Vec<bool>,
    /// How many input points did not fit.
    pub dropped: usize,
}

/// Default fixed cloud size.
pub const DEFAULT_MAX_POINTS: usize = 1024;

impl PaddedCloud {
    /// Pads `points` to `max_points`. When there are more, keeps an evenly strided subset
    /// (not the first ones: the input is sorted spatially, so truncation would cut a region)
    /// and reports the rest in `dropped`.
    pub fn from_points(points: &[CloudPoint], max_points: usize) -> Self {
        let n = points.len();
        let kept = n.min(max_points);
        let mut out = Self {
            points: vec![[0.0; 3]; max_points],
            labels: vec![UNLABELLED; max_points],
            valid: vec![false; max_points],
            dropped: n - kept,
        };
        for slot in 0..kept {
            // Strided pick: slot * n / kept is strictly increasing, so indices are distinct.
            let src = if n > max_points { slot * n / kept } else { slot };
            out.points[slot] = points[src].position;
            out.labels[slot] = points[src].label;
            out.valid[slot] = true;
        }
        out
    }

    /// Number of real points.
    pub fn len_valid(&self) -> usize {
        self.valid.iter().filter(|v| **v).count()
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{flat_cloth, folded_cloth, FLAT_Z};
    use super::super::CameraIntrinsics;
    use super::*;
    use crate::PerceptionConfig;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use std::time::Instant;

    #[test]
    fn flat_cloth_from_above_backprojects_onto_its_area() {
        let cloth = flat_cloth();
        let k = CameraIntrinsics::from_fov_y(320, 240, 60.0).unwrap();
        let cam = Camera::new(k, [0.0, 0.0, 0.5], [0.0; 3], [0.0, 1.0, 0.0]).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let opts = PerceptionConfig::default();
        let pts = cloth.capture(&[cam], true, &opts, &mut rng).unwrap();
        let v = opts.voxel_size;
        let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
        for p in &pts {
            assert!((p.position[2] - FLAT_Z).abs() < 1e-3, "z {}", p.position[2]);
            for k in 0..2 {
                lo[k] = lo[k].min(p.position[k]);
                hi[k] = hi[k].max(p.position[k]);
            }
        }
        for k in 0..2 {
            assert!((lo[k] + 0.1).abs() < v && (hi[k] - 0.1).abs() < v, "extent {lo:?} {hi:?}");
        }
        // One point per voxel of the 0.2 m square: 25 x 25 voxels, plus partial ones at the edges.
        let full = (0.2 / v) * (0.2 / v);
        assert!(pts.len() as f32 >= full && (pts.len() as f32) <= (0.2 / v + 1.0).powi(2), "{} points", pts.len());
        // Ideal labels follow the geometric split away from the fold line.
        let wrong = pts.iter().filter(|p| p.position[1].abs() > v && p.label != i8::from(p.position[1] > 0.0)).count();
        assert_eq!(wrong, 0);
    }

    #[test]
    fn folded_cloud_misses_the_covered_bottom_layer() {
        let cloth = folded_cloth();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let opts = PerceptionConfig::default();
        let pts = cloth.capture(&Camera::default_pair(), true, &opts, &mut rng).unwrap();
        // Region covered by the folded upper layer, away from its edges (cameras see under
        // an edge by about height / tan(elevation) ~ 1 cm).
        let covered = |p: &CloudPoint| p.position[0].abs() < 0.08 && p.position[1] < -0.015 && p.position[1] > -0.085;
        let in_region: Vec<_> = pts.iter().filter(|p| covered(p)).collect();
        let bottom = in_region.iter().filter(|p| p.label == 0).count();
        assert!(in_region.len() > 100, "{}", in_region.len());
        assert!(bottom * 50 <= in_region.len(), "bottom {bottom} of {}", in_region.len());
        // And what is seen there is the top layer.
        let top_z = FLAT_Z + 0.0075;
        assert!(in_region.iter().all(|p| (p.position[2] - top_z).abs() < 2e-3));
        // Nothing is seen on the now-empty upper half of the table.
        assert_eq!(pts.iter().filter(|p| p.position[1] > 0.01).count(), 0);
    }

    #[test]
    fn same_seed_same_noisy_cloud() {
        let cloth = flat_cloth();
        let opts = PerceptionConfig { depth_noise_std: 0.002, ..Default::default() };
        let cams = Camera::default_pair();
        let run = |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            cloth.capture(&cams, true, &opts, &mut rng).unwrap()
        };
        let (a, b, c) = (run(42), run(42), run(43));
        assert!(!a.is_empty());
        assert_eq!(a, b);
        assert_ne!(a, c);
        // The noise is there: the noisy cloud is thicker than the flat one.
        let spread = a.iter().map(|p| (p.position[2] - FLAT_Z).abs()).fold(0.0f32, f32::max);
        assert!(spread > 5e-4, "{spread}");
    }

    #[test]
    fn outlier_removal_drops_isolated_points() {
        let mut pts: Vec<CloudPoint> = (0..100)
            .map(|i| CloudPoint {
                position: [(i % 10) as f32 * 0.003, (i / 10) as f32 * 0.003, 0.0],
                particle: 0,
                label: 1,
            })
            .collect();
        pts.push(CloudPoint { position: [0.5, 0.5, 0.5], particle: 0, label: 0 });
        let kept = remove_outliers(&pts, 0.01, 4).unwrap();
        assert_eq!(kept.len(), 100);
        assert!(remove_outliers(&pts, 0.0, 4).is_err());
    }

    #[test]
    fn voxel_majority_and_padding() {
        let p = |x: f32, label| CloudPoint { position: [x, 0.001, 0.001], particle: 0, label };
        let pts = vec![p(0.001, 1), p(0.002, 0), p(0.003, 0), p(0.011, 1)];
        let v = voxel_downsample(&pts, 0.01).unwrap();
        assert_eq!(v.len(), 2);
        assert_eq!(v[0].label, 0);
        assert!((v[0].position[0] - 0.002).abs() < 1e-6);
        assert_eq!(v[1].label, 1);
        let padded = PaddedCloud::from_points(&v, 4);
        assert_eq!((padded.len_valid(), padded.dropped, padded.labels[3]), (2, 0, UNLABELLED));
        let many: Vec<_> = (0..10).map(|i| p(i as f32, 1)).collect();
        let padded = PaddedCloud::from_points(&many, 4);
        assert_eq!((padded.len_valid(), padded.dropped), (4, 6));
        assert_eq!(padded.points.iter().map(|q| q[0]).collect::<Vec<_>>(), vec![0.0, 2.0, 5.0, 7.0]);
    }

    #[test]
    fn capture_timing() {
        let cloth = flat_cloth();
        let cams = Camera::default_pair();
        let opts = PerceptionConfig::default();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let iters = 50;
        let t0 = Instant::now();
        let mut n = 0;
        for _ in 0..iters {
            n = cloth.capture(&cams, true, &opts, &mut rng).unwrap().len();
        }
        println!(
            "pipeline capture (2 views, outliers, voxel 8 mm): {:.1} us, {n} points",
            t0.elapsed().as_secs_f64() / iters as f64 * 1e6
        );
    }
}
