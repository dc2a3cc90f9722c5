//! The compositor of `render_mode = "rgb_array"` in the camera modes: every camera's view side
//! by side, then a top-down panel of the last cloud, in the one [`PALETTE`].

use serde::{Deserialize, Serialize};

use super::config::camera_error;
use super::perceiver::{scene, Perceiver};
use crate::camera::{render_into, Frame};
use crate::error::Result;
use crate::palette::PALETTE;
use crate::task::HalfFold;

/// An RGB image (`height x width x 3`, row-major), for `render_mode = "rgb_array"`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct RgbImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixels.
    pub data: Vec<u8>,
}

impl Perceiver {
    /// An RGB picture for `render_mode = "rgb_array"`: every camera's view side by side, then a
    /// top-down panel of the last cloud (upper orange, bottom blue, unlabelled grey, the fitted
    /// t = 0 polygon in white, the fold line in green) as tall as the views.
    pub fn render_rgb(&mut self, env: &HalfFold) -> Result<RgbImage> {
        let cfg = self.state.config.clone();
        let scene = scene(env);
        let opts = cfg.render_options(true);
        self.frames.resize_with(cfg.cameras.len(), Frame::default);
        for (cam, frame) in cfg.cameras.iter().zip(self.frames.iter_mut()) {
            render_into(cam, &scene, &opts, frame).map_err(|e| camera_error("perception", e))?;
        }
        let height = self.frames.iter().map(|f| f.height).max().unwrap_or(1);
        let panel = height;
        let width = self.frames.iter().map(|f| f.width).sum::<u32>() + panel;
        let (w, h) = (width as usize, height as usize);
        let mut data = vec![0u8; 3 * w * h];
        let mut x0 = 0usize;
        for f in &self.frames {
            let fw = f.width as usize;
            for row in 0..f.height as usize {
                let src = &f.rgb[3 * row * fw..3 * (row + 1) * fw];
                data[3 * (row * w + x0)..3 * (row * w + x0 + fw)].copy_from_slice(src);
            }
            x0 += fw;
        }
        self.draw_cloud_panel(&mut data, w, x0, panel as usize);
        Ok(RgbImage { width, height, data })
    }

    fn draw_cloud_panel(&self, data: &mut [u8], w: usize, x0: usize, side: usize) {
        let s = &self.state;
        // A 0.4 m square around the t = 0 polygon's centre, +x right, +y up.
        let poly = &s.segmentation.polygon;
        let c = if poly.is_empty() {
            [0.0, 0.0]
        } else {
            let k = poly.len() as f32;
            [poly.iter().map(|p| p[0]).sum::<f32>() / k, poly.iter().map(|p| p[1]).sum::<f32>() / k]
        };
        let half = 0.2f32;
        let scale = side as f32 / (2.0 * half);
        let to_px = |x: f32, y: f32| -> Option<(usize, usize)> {
            let col = ((x - c[0] + half) * scale).floor();
            let row = ((c[1] + half - y) * scale).floor();
            (col >= 0.0 && row >= 0.0 && (col as usize) < side && (row as usize) < side)
                .then_some((col as usize, row as usize))
        };
        let mut put = |col: usize, row: usize, rgb: [u8; 3]| {
            let i = 3 * (row * w + x0 + col);
            data[i..i + 3].copy_from_slice(&rgb);
        };
        for row in 0..side {
            for col in 0..side {
                put(col, row, PALETTE.panel);
            }
        }
        let line = |a: [f32; 2], b: [f32; 2], rgb: [u8; 3], put: &mut dyn FnMut(usize, usize, [u8; 3])| {
            let n = (((b[0] - a[0]).hypot(b[1] - a[1])) * scale * 2.0).ceil().max(1.0) as usize;
            for k in 0..=n {
                let t = k as f32 / n as f32;
                if let Some((col, row)) = to_px(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])) {
                    put(col, row, rgb);
                }
            }
        };
        for i in 0..poly.len() {
            line(poly[i], poly[(i + 1) % poly.len()], PALETTE.outline, &mut put);
        }
        if let Some([a, b]) = s.segmentation.fold_segment {
            line(a, b, PALETTE.target, &mut put);
        }
        // Points drawn lowest first, so the top layer shows.
        let mut order: Vec<usize> = (0..s.last.points.len()).filter(|&i| s.last.valid[i]).collect();
        order.sort_by(|&a, &b| s.last.points[a][2].total_cmp(&s.last.points[b][2]));
        let r = (0.003 * scale).round().max(1.0) as i64;
        for i in order {
            let p = s.last.points[i];
            let rgb = match s.last.labels[i] {
                1 => PALETTE.upper,
                0 => PALETTE.bottom,
                _ => PALETTE.unlabelled,
            };
            if let Some((col, row)) = to_px(p[0], p[1]) {
                for dr in -r..=r {
                    for dc in -r..=r {
                        let (cc, rr) = (col as i64 + dc, row as i64 + dr);
                        if cc >= 0 && rr >= 0 && (cc as usize) < side && (rr as usize) < side {
                            put(cc as usize, rr as usize, rgb);
                        }
                    }
                }
            }
        }
    }
}
