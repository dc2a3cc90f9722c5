//! The picture of the particle modes (`render_mode = "rgb_array"`): a top view (x right, y up)
//! beside a side view (x right, z up, seen from -y), drawn in the one palette. The camera modes
//! draw the cameras' views instead (the perception compositor).

use serde::{Deserialize, Serialize};

use crate::config::EnvConfig;
use crate::palette::PALETTE;
use crate::perception::RgbImage;
use crate::task::HalfFold;

/// What the picture frames.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParticleView {
    /// Centre of the framed square (xy, metres).
    pub center: [f32; 2],
    /// Half the side of the framed square (metres).
    pub half_extent: f32,
    /// Side of each panel in pixels.
    pub panel: u32,
    /// Radius of a particle's dot (metres).
    pub dot: f32,
    /// Rows left blank above the panels (for a caption).
    pub header: u32,
}

impl ParticleView {
    /// A view that frames the cloth of `config` with room for the gripper.
    pub fn framing(config: &EnvConfig) -> Self {
        let c = &config.cloth;
        let [w, h] = c.extent();
        let span = w.max(h) as f32;
        Self {
            center: config.pose.translation,
            half_extent: 0.75 * span + 0.03,
            panel: 320,
            dot: 0.45 * span / (c.resolution.max(3) - 1) as f32,
            header: 0,
        }
    }
}

/// The top and side view of `task`'s current state, `(2 * panel + 4) x (panel + header)` pixels.
pub fn render_particles(task: &HalfFold, view: &ParticleView) -> RgbImage {
    let size = view.panel as f32;
    let (w, h) = (2 * view.panel + 4, view.panel + view.header);
    let mut canvas = Canvas::new(w, h, PALETTE.paper);
    let scale = size / (2.0 * view.half_extent);
    let header = view.header as f32;
    let [cx, cy] = view.center;
    let top = |x: f32, y: f32| ((x - cx + view.half_extent) * scale, header + (view.half_extent - (y - cy)) * scale);
    let z0 = size * 0.85; // the table's pixel row in the side view
    let side = |x: f32, z: f32| (size + 4.0 + (x - cx + view.half_extent) * scale, header + z0 - z * scale);

    canvas.rect(size + 4.0, header + z0, 2.0 * size + 4.0, header + size, PALETTE.table);
    canvas.rect(size + 1.5, header, size + 2.5, header + size, PALETTE.rule);
    let points = task.positions();
    let colour = |i: usize| if task.labels()[i] == 0 { PALETTE.bottom } else { PALETTE.upper };
    let r = (view.dot * scale).max(1.5);
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| points[a][2].total_cmp(&points[b][2])); // low first: the top layer shows
    for &i in &order {
        let (x, y) = top(points[i][0], points[i][1]);
        canvas.disc(x, y, r, colour(i));
    }
    order.sort_by(|&a, &b| points[b][1].total_cmp(&points[a][1])); // far (large y) first
    for &i in &order {
        let (x, z) = side(points[i][0], points[i][2]);
        canvas.disc(x, z, r, colour(i));
    }
    let ring = (0.012 * scale).max(4.0);
    let (g, q) = (task.gripper(), task.place());
    for (x, y) in [top(q[0], q[1]), side(q[0], q[2])] {
        canvas.ring(x, y, ring, 2.0, PALETTE.target);
    }
    for (x, y) in [top(g[0], g[1]), side(g[0], g[2])] {
        canvas.line((x - ring, y - ring), (x + ring, y + ring), 3.0, PALETTE.gripper);
        canvas.line((x - ring, y + ring), (x + ring, y - ring), 3.0, PALETTE.gripper);
    }
    canvas.into_image()
}

/// An RGB raster with the few shapes the picture needs (pixel centres at +0.5).
struct Canvas {
    w: u32,
    h: u32,
    data: Vec<u8>,
}

impl Canvas {
    fn new(w: u32, h: u32, fill: [u8; 3]) -> Self {
        Self { w, h, data: fill.repeat((w * h) as usize) }
    }

    /// Sets every pixel whose centre satisfies `inside`, within the box `[x0, x1] x [y0, y1]`.
    fn fill(&mut self, (x0, y0, x1, y1): (f32, f32, f32, f32), rgb: [u8; 3], inside: impl Fn(f32, f32) -> bool) {
        let cols = (x0.floor().max(0.0) as u32)..(x1.ceil().max(0.0) as u32).min(self.w);
        for row in (y0.floor().max(0.0) as u32)..(y1.ceil().max(0.0) as u32).min(self.h) {
            for col in cols.clone() {
                if inside(col as f32 + 0.5, row as f32 + 0.5) {
                    let i = 3 * (row * self.w + col) as usize;
                    self.data[i..i + 3].copy_from_slice(&rgb);
                }
            }
        }
    }

    fn rect(&mut self, x0: f32, y0: f32, x1: f32, y1: f32, rgb: [u8; 3]) {
        self.fill((x0, y0, x1, y1), rgb, |_, _| true);
    }

    fn disc(&mut self, cx: f32, cy: f32, r: f32, rgb: [u8; 3]) {
        self.fill((cx - r, cy - r, cx + r, cy + r), rgb, |x, y| (x - cx).powi(2) + (y - cy).powi(2) <= r * r);
    }

    fn ring(&mut self, cx: f32, cy: f32, r: f32, width: f32, rgb: [u8; 3]) {
        let inner = (r - width).max(0.0);
        self.fill((cx - r, cy - r, cx + r, cy + r), rgb, |x, y| {
            let d2 = (x - cx).powi(2) + (y - cy).powi(2);
            inner * inner <= d2 && d2 <= r * r
        });
    }

    fn line(&mut self, a: (f32, f32), b: (f32, f32), width: f32, rgb: [u8; 3]) {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = (dx * dx + dy * dy).max(1e-12);
        let half = width / 2.0;
        let bbox = (a.0.min(b.0) - half, a.1.min(b.1) - half, a.0.max(b.0) + half, a.1.max(b.1) + half);
        self.fill(bbox, rgb, |x, y| {
            let t = (((x - a.0) * dx + (y - a.1) * dy) / len2).clamp(0.0, 1.0);
            (x - a.0 - t * dx).powi(2) + (y - a.1 - t * dy).powi(2) <= half * half
        });
    }

    fn into_image(self) -> RgbImage {
        RgbImage { width: self.w, height: self.h, data: self.data }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_picture_shows_both_halves_the_gripper_and_the_place() {
        let task = HalfFold::new(EnvConfig::default()).unwrap();
        let view = ParticleView { header: 18, ..ParticleView::framing(task.config()) };
        let image = render_particles(&task, &view);
        assert_eq!((image.width, image.height), (2 * 320 + 4, 320 + 18));
        let has = |rgb: [u8; 3]| image.data.chunks_exact(3).any(|p| p == rgb);
        for rgb in [PALETTE.upper, PALETTE.bottom, PALETTE.gripper, PALETTE.target, PALETTE.table, PALETTE.paper] {
            assert!(has(rgb), "{rgb:?} missing");
        }
        // The header rows stay blank for a caption.
        assert!(image.data[..3 * 18 * image.width as usize].chunks_exact(3).all(|p| p == PALETTE.paper));
    }
}
