//! Software z-buffer renderer: depth, RGB and per-pixel surface ids of the cloth
//! (both faces), the table plane (z = 0) and the gripper (a sphere).
//!
//! The table is intersected analytically per pixel (1/z of a plane is affine in the
//! image), which also clears the buffers; cloth triangles are rasterised with
//! barycentric edge functions over their bounding boxes; the gripper sphere is
//! ray-cast over its projected bounding box.

use super::{Camera, CameraError};
use crate::math::{cross, dot, finite3, norm, sub};
use crate::palette::{Palette, PALETTE};

/// Id stored for pixels that do not see a cloth triangle / particle.
pub const NO_ID: u32 = u32::MAX;

/// Points closer than this to the camera plane are not rendered (metres).
const NEAR: f32 = 1e-3;
/// Barycentric tolerance: shared edges must not leave holes through which the table shows.
const EDGE_EPS: f32 = 1e-5;

/// What a pixel sees first along its ray.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
#[repr(u8)]
pub enum Surface {
    /// Nothing (outside the table).
    #[default]
    Empty = 0,
    /// The table top (z = 0).
    Table = 1,
    /// A cloth triangle (either face).
    Cloth = 2,
    /// The gripper.
    Gripper = 3,
}

/// The geometry to render, as plain slices.
#[derive(Debug, Clone, Copy)]
pub struct ClothScene<'a> {
    /// Cloth particle positions (world, metres).
    pub positions: &'a [[f32; 3]],
    /// Cloth triangles indexing `positions`.
    pub triangles: &'a [[u32; 3]],
    /// Per-particle labels (1 = upper half, 0 = bottom); colours the RGB image.
    pub labels: &'a [u8],
    /// Gripper centre (world), drawn as a sphere of [`RenderOptions::gripper_radius`].
    pub gripper: Option<[f32; 3]>,
}

impl ClothScene<'_> {
    /// Checks lengths, indices and finiteness.
    pub fn validate(&self) -> Result<(), CameraError> {
        let n = self.positions.len();
        if self.labels.len() != n {
            return Err(CameraError::InvalidInput {
                field: "labels",
                reason: format!("length {} must equal positions length {n}", self.labels.len()),
            });
        }
        if let Some(i) = self.positions.iter().position(|p| !finite3(*p)) {
            return Err(CameraError::InvalidInput {
                field: "positions",
                reason: format!("position {i} is not finite"),
            });
        }
        if let Some(t) = self.triangles.iter().position(|t| t.iter().any(|&v| v as usize >= n)) {
            return Err(CameraError::InvalidInput {
                field: "triangles",
                reason: format!("triangle {t} indexes past the {n} positions"),
            });
        }
        if let Some(g) = self.gripper {
            if !finite3(g) {
                return Err(CameraError::InvalidInput { field: "gripper", reason: "must be finite".to_string() });
            }
        }
        Ok(())
    }
}

/// Rendering switches.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RenderOptions {
    /// Half side of the square table quad at z = 0 (metres, >= 0; 0 hides the table).
    pub table_half_extent: f32,
    /// Gripper sphere radius (metres, > 0).
    pub gripper_radius: f32,
    /// Whether to render colour; depth and ids are always produced.
    pub rgb: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self { table_half_extent: 0.5, gripper_radius: 0.012, rgb: true }
    }
}

impl RenderOptions {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), CameraError> {
        if !(self.table_half_extent.is_finite() && self.table_half_extent >= 0.0) {
            return Err(CameraError::InvalidOption {
                field: "table_half_extent",
                reason: format!("must be finite and >= 0, got {}", self.table_half_extent),
            });
        }
        if !(self.gripper_radius.is_finite() && self.gripper_radius > 0.0) {
            return Err(CameraError::InvalidOption {
                field: "gripper_radius",
                reason: format!("must be finite and > 0, got {}", self.gripper_radius),
            });
        }
        Ok(())
    }
}

/// One rendered view; all buffers are row-major, `index = row * width + col`.
#[derive(Debug, Clone, Default)]
pub struct Frame {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Camera-frame z in metres; `f32::INFINITY` where nothing is seen.
    pub depth: Vec<f32>,
    /// RGB, `height x width x 3`; empty when [`RenderOptions::rgb`] is off.
    pub rgb: Vec<u8>,
    /// Nearest surface per pixel.
    pub surface: Vec<Surface>,
    /// Cloth triangle seen per pixel, or [`NO_ID`].
    pub triangle: Vec<u32>,
    /// Cloth particle nearest (barycentrically) to the seen point, or [`NO_ID`].
    pub particle: Vec<u32>,
    /// Cloth triangles skipped because a vertex was behind the near plane.
    pub culled_triangles: usize,
    inv_z: Vec<f32>,
    cam: Vec<[f32; 3]>,
    scr: Vec<[f32; 3]>,
    shade: Vec<f32>,
    col_terms: Vec<[f32; 3]>,
}

#[cfg(test)] // helpers of the tests
impl Frame {
    /// Buffer index of pixel `(col, row)`.
    pub fn index(&self, col: u32, row: u32) -> usize {
        row as usize * self.width as usize + col as usize
    }

    /// Boolean cloth mask (pixels whose nearest surface is cloth).
    pub fn cloth_mask(&self) -> Vec<bool> {
        self.surface.iter().map(|s| *s == Surface::Cloth).collect()
    }
}

/// Renders one view into a new [`Frame`] (the pipeline renders into reused frames).
#[cfg(test)]
pub(crate) fn render(camera: &Camera, scene: &ClothScene<'_>, opts: &RenderOptions) -> Result<Frame, CameraError> {
    let mut f = Frame::default();
    render_into(camera, scene, opts, &mut f)?;
    Ok(f)
}

/// Renders one view, reusing `frame`'s buffers (no allocation once sized).
pub fn render_into(
    camera: &Camera,
    scene: &ClothScene<'_>,
    opts: &RenderOptions,
    frame: &mut Frame,
) -> Result<(), CameraError> {
    let pose = camera.pose()?;
    scene.validate()?;
    opts.validate()?;
    let k = camera.intrinsics;
    let (w, h) = (k.width as usize, k.height as usize);
    let n = w * h;
    frame.width = k.width;
    frame.height = k.height;
    frame.culled_triangles = 0;
    frame.depth.resize(n, 0.0);
    frame.inv_z.resize(n, 0.0);
    frame.surface.resize(n, Surface::Empty);
    frame.triangle.resize(n, NO_ID);
    frame.particle.resize(n, NO_ID);

    // Ray direction (camera z = 1) of pixel (u, v): D = A u + B v + C in world coordinates.
    let a_dir = [pose.right[0] / k.fx, pose.right[1] / k.fx, pose.right[2] / k.fx];
    let b_dir = [pose.down[0] / k.fy, pose.down[1] / k.fy, pose.down[2] / k.fy];
    let c_dir = [
        pose.forward[0] - a_dir[0] * k.cx - b_dir[0] * k.cy,
        pose.forward[1] - a_dir[1] * k.cx - b_dir[1] * k.cy,
        pose.forward[2] - a_dir[2] * k.cx - b_dir[2] * k.cy,
    ];

    // Table pass (also clears every buffer).
    let e = pose.eye;
    let half = opts.table_half_extent;
    let table_on = half > 0.0 && e[2] != 0.0;
    let inv_ez = if table_on { 1.0 / e[2] } else { 0.0 };
    frame.triangle.fill(NO_ID);
    frame.particle.fill(NO_ID);
    if table_on {
        // Per-column ray terms once, so the per-pixel loop is loads + FMAs and vectorises.
        frame.col_terms.clear();
        frame.col_terms.extend((0..w).map(|col| {
            let u = col as f32 + 0.5;
            [a_dir[0] * u, a_dir[1] * u, a_dir[2] * u]
        }));
        for (row, iz_row) in frame.inv_z.chunks_exact_mut(w).enumerate() {
            let v = row as f32 + 0.5;
            let base = [b_dir[0] * v + c_dir[0], b_dir[1] * v + c_dir[1], b_dir[2] * v + c_dir[2]];
            for (iz, t) in iz_row.iter_mut().zip(frame.col_terms.iter()) {
                // 1/z of the plane hit; x*w = e.x*w + D.x avoids a division for the extent test.
                let wz = -(t[2] + base[2]) * inv_ez;
                let lim = half * wz;
                let inside = ((e[0] * wz + t[0] + base[0]).abs() <= lim)
                    & ((e[1] * wz + t[1] + base[1]).abs() <= lim)
                    & (wz > 0.0);
                *iz = if inside { wz } else { 0.0 };
            }
        }
    } else {
        frame.inv_z.fill(0.0);
    }
    for (s, &wz) in frame.surface.iter_mut().zip(frame.inv_z.iter()) {
        *s = if wz > 0.0 { Surface::Table } else { Surface::Empty };
    }

    // Vertex transform, once per particle.
    frame.cam.clear();
    frame.scr.clear();
    for &p in scene.positions {
        let c = pose.world_to_camera(p);
        frame.cam.push(c);
        if c[2] > NEAR {
            let iz = 1.0 / c[2];
            frame.scr.push([k.fx * c[0] * iz + k.cx, k.fy * c[1] * iz + k.cy, iz]);
        } else {
            frame.scr.push([0.0, 0.0, -1.0]);
        }
    }

    // Cloth pass.
    let (wf, hf) = (w as f32, h as f32);
    for (ti, tri) in scene.triangles.iter().enumerate() {
        let (ia, ib, ic) = (tri[0] as usize, tri[1] as usize, tri[2] as usize);
        let (pa, pb, pc) = (frame.scr[ia], frame.scr[ib], frame.scr[ic]);
        if pa[2] <= 0.0 || pb[2] <= 0.0 || pc[2] <= 0.0 {
            frame.culled_triangles += 1;
            continue;
        }
        let minx = pa[0].min(pb[0]).min(pc[0]);
        let maxx = pa[0].max(pb[0]).max(pc[0]);
        let miny = pa[1].min(pb[1]).min(pc[1]);
        let maxy = pa[1].max(pb[1]).max(pc[1]);
        if maxx < 0.5 || maxy < 0.5 || minx > wf - 0.5 || miny > hf - 0.5 {
            continue;
        }
        // Pixels whose centre (col + 0.5) lies in [min, max].
        let col0 = (minx - 0.5).ceil().max(0.0) as usize;
        let col1 = ((maxx - 0.5).floor() as isize).min(w as isize - 1);
        let row0 = (miny - 0.5).ceil().max(0.0) as usize;
        let row1 = ((maxy - 0.5).floor() as isize).min(h as isize - 1);
        if col1 < col0 as isize || row1 < row0 as isize {
            continue;
        }
        let (col1, row1) = (col1 as usize, row1 as usize);
        // Work relative to the first sampled pixel centre: small numbers, small rounding errors.
        let ox = col0 as f32 + 0.5;
        let oy = row0 as f32 + 0.5;
        let (ax, ay) = (pa[0] - ox, pa[1] - oy);
        let (bx, by) = (pb[0] - ox, pb[1] - oy);
        let (cx, cy) = (pc[0] - ox, pc[1] - oy);
        let area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
        if area.abs() <= 1e-9 || area.is_nan() {
            continue; // edge-on: its neighbours cover the pixels
        }
        let ia_ = 1.0 / area;
        // l0 = edge(b, c, p) / area etc.; each is affine: A x + B y + C.
        let (a0, b0, c0) = (-(cy - by) * ia_, (cx - bx) * ia_, ((cy - by) * bx - (cx - bx) * by) * ia_);
        let (a1, b1, c1) = (-(ay - cy) * ia_, (ax - cx) * ia_, ((ay - cy) * cx - (ax - cx) * cy) * ia_);
        let (a2, b2, c2) = (-(by - ay) * ia_, (bx - ax) * ia_, ((by - ay) * ax - (bx - ax) * ay) * ia_);
        let (wa, wb, wc) = (pa[2], pb[2], pc[2]);
        let (aw, bw, cw) = (a0 * wa + a1 * wb + a2 * wc, b0 * wa + b1 * wb + b2 * wc, c0 * wa + c1 * wb + c2 * wc);
        for row in row0..=row1 {
            let y = (row - row0) as f32;
            let mut l0 = b0 * y + c0;
            let mut l1 = b1 * y + c1;
            let mut l2 = b2 * y + c2;
            let mut wz = bw * y + cw;
            let off = row * w;
            for col in col0..=col1 {
                let i = off + col;
                if l0 >= -EDGE_EPS && l1 >= -EDGE_EPS && l2 >= -EDGE_EPS && wz > frame.inv_z[i] {
                    frame.inv_z[i] = wz;
                    frame.surface[i] = Surface::Cloth;
                    frame.triangle[i] = ti as u32;
                    // Perspective-correct barycentrics are l_k * w_k (up to a common factor).
                    let (q0, q1, q2) = (l0 * wa, l1 * wb, l2 * wc);
                    frame.particle[i] = if q0 >= q1 && q0 >= q2 {
                        tri[0]
                    } else if q1 >= q2 {
                        tri[1]
                    } else {
                        tri[2]
                    };
                }
                l0 += a0;
                l1 += a1;
                l2 += a2;
                wz += aw;
            }
        }
    }

    // Gripper pass: ray-cast a sphere over its projected bounding box.
    let r = opts.gripper_radius;
    let gripper_cam = scene.gripper.map(|g| pose.world_to_camera(g)).filter(|c| c[2] - r > NEAR);
    if let Some(gc) = gripper_cam {
        let (mut minx, mut maxx, mut miny, mut maxy) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
        for corner in 0..8 {
            let q = [
                gc[0] + if corner & 1 == 0 { -r } else { r },
                gc[1] + if corner & 2 == 0 { -r } else { r },
                gc[2] + if corner & 4 == 0 { -r } else { r },
            ];
            let (u, v) = (k.fx * q[0] / q[2] + k.cx, k.fy * q[1] / q[2] + k.cy);
            minx = minx.min(u);
            maxx = maxx.max(u);
            miny = miny.min(v);
            maxy = maxy.max(v);
        }
        let col0 = minx.floor().clamp(0.0, wf) as usize;
        let col1 = maxx.ceil().clamp(0.0, wf) as usize;
        let row0 = miny.floor().clamp(0.0, hf) as usize;
        let row1 = maxy.ceil().clamp(0.0, hf) as usize;
        let cc = dot(gc, gc) - r * r;
        for row in row0..row1 {
            let dy = (row as f32 + 0.5 - k.cy) / k.fy;
            for col in col0..col1 {
                let d = [(col as f32 + 0.5 - k.cx) / k.fx, dy, 1.0];
                let dd = dot(d, d);
                let dc = dot(d, gc);
                let disc = dc * dc - dd * cc;
                if disc < 0.0 {
                    continue;
                }
                let t = (dc - disc.sqrt()) / dd;
                let i = row * w + col;
                if t > NEAR && 1.0 / t > frame.inv_z[i] {
                    frame.inv_z[i] = 1.0 / t;
                    frame.surface[i] = Surface::Gripper;
                    frame.triangle[i] = NO_ID;
                    frame.particle[i] = NO_ID;
                }
            }
        }
    }

    // Resolve: depth, and colour lit by |normal . view| so both cloth faces are shaded.
    for (d, &wz) in frame.depth.iter_mut().zip(frame.inv_z.iter()) {
        // Divide unconditionally (1/0 = inf is harmless) so the loop vectorises.
        let z = 1.0 / wz;
        *d = if wz > 0.0 { z } else { f32::INFINITY };
    }
    if !opts.rgb {
        frame.rgb.clear();
        return Ok(());
    }
    frame.shade.clear();
    for tri in scene.triangles {
        let (a, b, c) = (frame.cam[tri[0] as usize], frame.cam[tri[1] as usize], frame.cam[tri[2] as usize]);
        let nrm = cross(sub(b, a), sub(c, a));
        let centroid = [(a[0] + b[0] + c[0]) / 3.0, (a[1] + b[1] + c[1]) / 3.0, (a[2] + b[2] + c[2]) / 3.0];
        let denom = norm(nrm) * norm(centroid);
        frame.shade.push(if denom > 0.0 { (dot(nrm, centroid) / denom).abs() } else { 1.0 });
    }
    frame.rgb.resize(3 * n, 0);
    let to_u8 = |c: [f32; 3]| [c[0] as u8, c[1] as u8, c[2] as u8];
    let (bg, table) = (PALETTE.background, PALETTE.table);
    let (upper, bottom, gripper) =
        (Palette::f32(PALETTE.upper), Palette::f32(PALETTE.bottom), Palette::f32(PALETTE.gripper));
    for (i, px) in frame.rgb.chunks_exact_mut(3).enumerate() {
        let color = match frame.surface[i] {
            Surface::Empty => bg,
            Surface::Table => table,
            Surface::Cloth => {
                let s = 0.3 + 0.7 * frame.shade[frame.triangle[i] as usize];
                let base = if scene.labels[frame.particle[i] as usize] == 1 { upper } else { bottom };
                to_u8([base[0] * s, base[1] * s, base[2] * s])
            }
            Surface::Gripper => {
                let (col, row) = ((i % w) as f32, (i / w) as f32);
                let s = match gripper_cam {
                    Some(gc) => {
                        let t = frame.depth[i];
                        let d = [(col + 0.5 - k.cx) / k.fx, (row + 0.5 - k.cy) / k.fy, 1.0];
                        let nn = sub([d[0] * t, d[1] * t, t], gc);
                        let denom = norm(nn) * norm(d);
                        if denom > 0.0 {
                            (dot(nn, d) / denom).abs()
                        } else {
                            1.0
                        }
                    }
                    None => 1.0,
                };
                let s = 0.4 + 0.6 * s;
                to_u8([gripper[0] * s, gripper[1] * s, gripper[2] * s])
            }
        };
        px.copy_from_slice(&color);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{flat_cloth, folded_cloth, FLAT_Z};
    use super::*;
    use std::time::Instant;

    fn top_camera() -> Camera {
        let k = super::super::CameraIntrinsics::from_fov_y(320, 240, 60.0).unwrap();
        Camera::new(k, [0.0, 0.0, 0.5], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]).unwrap()
    }

    #[test]
    fn flat_cloth_from_above_has_exact_depth_and_no_holes() {
        let cloth = flat_cloth();
        let cam = top_camera();
        let f = render(&cam, &cloth.scene(None), &RenderOptions::default()).unwrap();
        let pose = cam.pose().unwrap();
        let mut cloth_px = 0;
        let mut inner_holes = 0;
        for row in 0..f.height {
            for col in 0..f.width {
                let i = f.index(col, row);
                let p = cam.backproject(&pose, col, row, if f.depth[i].is_finite() { f.depth[i] } else { 1.0 });
                let inside = p[0].abs() < 0.098 && p[1].abs() < 0.098;
                if f.surface[i] == Surface::Cloth {
                    cloth_px += 1;
                    assert!((f.depth[i] - (0.5 - FLAT_Z)).abs() < 1e-4, "depth {}", f.depth[i]);
                } else if inside {
                    inner_holes += 1;
                }
            }
        }
        assert_eq!(inner_holes, 0);
        // Expected pixels: area / pixel footprint at that depth.
        let foot = (0.5 - FLAT_Z) / cam.intrinsics.fx;
        let expected = (0.2 / foot) * (0.2 / foot);
        let rel = (cloth_px as f32 - expected).abs() / expected;
        assert!(rel < 0.03, "cloth pixels {cloth_px} vs expected {expected}");
        assert_eq!(f.rgb.len(), 320 * 240 * 3);
    }

    #[test]
    fn folded_cloth_top_layer_hides_bottom_layer() {
        let cloth = folded_cloth();
        let cam = top_camera();
        let f = render(&cam, &cloth.scene(None), &RenderOptions::default()).unwrap();
        let (mut upper, mut bottom) = (0, 0);
        for (i, s) in f.surface.iter().enumerate() {
            if *s == Surface::Cloth {
                if cloth.labels[f.particle[i] as usize] == 1 {
                    upper += 1
                } else {
                    bottom += 1
                }
            }
        }
        // From straight above only the upper layer (and the hinge row) is visible.
        assert!(bottom * 20 < upper, "upper {upper} bottom {bottom}");
    }

    #[test]
    fn gripper_is_drawn_and_occludes() {
        let cloth = flat_cloth();
        let cam = top_camera();
        let f = render(&cam, &cloth.scene(Some([0.0, 0.0, 0.1])), &RenderOptions::default()).unwrap();
        let centre = f.index(160, 120);
        assert_eq!(f.surface[centre], Surface::Gripper);
        assert!((f.depth[centre] - (0.4 - 0.012)).abs() < 1e-3, "{}", f.depth[centre]);
        let g = f.surface.iter().filter(|s| **s == Surface::Gripper).count();
        // Disc radius in pixels ~ r f / z.
        let rp = 0.012 * cam.intrinsics.fx / 0.4;
        let expected = std::f32::consts::PI * rp * rp;
        assert!((g as f32 - expected).abs() / expected < 0.15, "{g} vs {expected}");
        assert!(f.rgb[3 * centre] < 60);
    }

    #[test]
    fn render_timing_two_default_views() {
        let cloth = flat_cloth();
        let mut lifted = cloth.positions.clone();
        // Lift the pick corner region a bit so the view is not trivially flat.
        for p in lifted.iter_mut() {
            let d = ((p[0] + 0.1).powi(2) + (p[1] - 0.1).powi(2)).sqrt();
            p[2] += (0.08 - 0.5 * d).max(0.0);
        }
        let scene = ClothScene {
            positions: &lifted,
            triangles: &cloth.triangles,
            labels: &cloth.labels,
            gripper: Some([-0.1, 0.1, 0.09]),
        };
        assert_eq!(scene.triangles.len(), 1152);
        let cams = Camera::default_pair();
        let mut frames = [Frame::default(), Frame::default()];
        for opts in [RenderOptions::default(), RenderOptions { rgb: false, ..Default::default() }] {
            let iters = 300;
            let t0 = Instant::now();
            for _ in 0..iters {
                for (c, f) in cams.iter().zip(frames.iter_mut()) {
                    render_into(c, &scene, &opts, f).unwrap();
                }
            }
            let per_view = t0.elapsed().as_secs_f64() / (2 * iters) as f64;
            println!("render 320x240, 1152 triangles, rgb={}: {:.1} us per view", opts.rgb, per_view * 1e6);
        }
        // Breakdown: the per-pixel passes alone (no triangles).
        let empty = ClothScene { positions: &[], triangles: &[], labels: &[], gripper: None };
        let t0 = Instant::now();
        for _ in 0..300 {
            render_into(&cams[0], &empty, &RenderOptions { rgb: false, ..Default::default() }, &mut frames[0]).unwrap();
        }
        println!(
            "per-pixel passes only (table, clear, depth): {:.1} us per view",
            t0.elapsed().as_secs_f64() / 300.0 * 1e6
        );
        for c in &cams {
            render_into(c, &scene, &RenderOptions::default(), &mut frames[0]).unwrap();
        }
        for f in &frames {
            let c = f.surface.iter().filter(|s| **s == Surface::Cloth).count();
            assert!(c > 2000, "cloth pixels {c}");
        }
    }
}
