//! Simulated calibrated RGB-D cameras and the paper's observation pipeline (SPEC §3).
//!
//! Pure functions over plain slices; nothing here knows about the physics engine.
//! A scene hands in cloth particle positions (metres, world frame, z up, table top
//! at z = 0), the cloth triangles, per-particle labels (1 = upper half that gets
//! folded, 0 = bottom) and optionally the gripper position.
//!
//! * `raster`: software z-buffer renderer (depth, RGB, per-pixel surface ids).
//! * `cloud`: the capture pipeline ([`Pipeline`]): back-projection of the cloth mask, depth
//!   noise, outlier removal, voxel downsampling, fixed-size padding for RL.
//! * `polygon`: contour tracing and polygon fitting in the table plane.
//! * `labels`: t = 0 segmentation (polygon + fold segment), ideal tracking and tracker
//!   label noise.
//! * `iou`: occupancy IoU estimate of the folded layer against a reference (the metric's
//!   kernel).
//!
//! The module is private: the crate root re-exports the types a perception config or
//! observation holds.
//!
//! Pixel convention: pixel `(col, row)` covers `[col, col+1) x [row, row+1)` and
//! is sampled at its centre `(col + 0.5, row + 0.5)`; camera frame is OpenCV-like
//! (x right, y down, z forward), depth is the camera-frame z in metres.

mod cloud;
mod iou;
mod labels;
mod polygon;
mod raster;

// What the crate root re-exports: the types a perception config or observation holds.
pub use cloud::{CloudPoint, PaddedCloud, UNLABELLED};
pub use labels::{FoldLine, InitialSegmentation, LabelNoise};
pub use polygon::PolygonFitOptions;
pub use raster::RenderOptions;
// The pipeline's parts, for the perception module.
pub(crate) use cloud::{add_depth_noise, Pipeline, DEFAULT_MAX_POINTS};
pub(crate) use iou::estimate_fold_iou;
pub(crate) use labels::LabelNoiseModel;
pub(crate) use raster::{render_into, ClothScene, Frame, Surface};

use crate::math::{cross, dot, finite3, norm, normalize, sub};
use serde::{Deserialize, Serialize};

/// Errors of the camera module; every variant names the offending field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CameraError {
    /// A camera parameter (intrinsics or extrinsics) is out of range.
    #[error("invalid camera parameter `{field}`: {reason}")]
    InvalidCamera {
        /// Dotted field path, e.g. `intrinsics.width`.
        field: &'static str,
        /// What is wrong and the allowed range.
        reason: String,
    },
    /// Scene or point data handed in is inconsistent (lengths, indices, non-finite values).
    #[error("invalid input `{field}`: {reason}")]
    InvalidInput {
        /// Name of the argument or field.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A processing option is out of range.
    #[error("invalid option `{field}`: {reason}")]
    InvalidOption {
        /// Name of the option.
        field: &'static str,
        /// What is wrong and the allowed range.
        reason: String,
    },
}

fn cam_err(field: &'static str, reason: impl Into<String>) -> CameraError {
    CameraError::InvalidCamera { field, reason: reason.into() }
}

/// Largest accepted image side, in pixels.
pub const MAX_IMAGE_SIDE: u32 = 4096;

/// Pinhole intrinsics in pixels (no distortion).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraIntrinsics {
    /// Image width in pixels, 1..=4096.
    pub width: u32,
    /// Image height in pixels, 1..=4096.
    pub height: u32,
    /// Focal length along x in pixels, finite and > 0.
    pub fx: f32,
    /// Focal length along y in pixels, finite and > 0.
    pub fy: f32,
    /// Principal point x in pixels (continuous coordinates, `width / 2` is the centre).
    pub cx: f32,
    /// Principal point y in pixels (continuous coordinates, `height / 2` is the centre).
    pub cy: f32,
}

impl CameraIntrinsics {
    /// Square-pixel intrinsics from a vertical field of view in degrees (0, 180), principal point centred.
    pub fn from_fov_y(width: u32, height: u32, fov_y_deg: f32) -> Result<Self, CameraError> {
        if !(fov_y_deg.is_finite() && fov_y_deg > 0.0 && fov_y_deg < 180.0) {
            return Err(cam_err("fov_y_deg", format!("must be in (0, 180) degrees, got {fov_y_deg}")));
        }
        let fy = 0.5 * height as f32 / (0.5 * fov_y_deg.to_radians()).tan();
        let k = Self { width, height, fx: fy, fy, cx: 0.5 * width as f32, cy: 0.5 * height as f32 };
        k.validate()?;
        Ok(k)
    }

    /// Checks ranges; the error names the field and the allowed range.
    pub fn validate(&self) -> Result<(), CameraError> {
        if !(1..=MAX_IMAGE_SIDE).contains(&self.width) {
            return Err(cam_err("intrinsics.width", format!("must be in 1..={MAX_IMAGE_SIDE}, got {}", self.width)));
        }
        if !(1..=MAX_IMAGE_SIDE).contains(&self.height) {
            return Err(cam_err("intrinsics.height", format!("must be in 1..={MAX_IMAGE_SIDE}, got {}", self.height)));
        }
        for (field, v) in [("intrinsics.fx", self.fx), ("intrinsics.fy", self.fy)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(cam_err(field, format!("must be finite and > 0, got {v}")));
            }
        }
        for (field, v) in [("intrinsics.cx", self.cx), ("intrinsics.cy", self.cy)] {
            if !v.is_finite() {
                return Err(cam_err(field, format!("must be finite, got {v}")));
            }
        }
        Ok(())
    }

    /// Number of pixels, `width * height`.
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }
}

/// A calibrated camera: intrinsics plus look-at extrinsics in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    /// Pinhole intrinsics.
    pub intrinsics: CameraIntrinsics,
    /// Optical centre in world coordinates (metres).
    pub eye: [f32; 3],
    /// Point the optical axis passes through; must differ from `eye`.
    pub target: [f32; 3],
    /// World direction that appears upwards in the image; must not be parallel to the optical axis.
    pub up: [f32; 3],
}

/// Rigid camera pose derived from a [`Camera`]: world axes of the camera frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraPose {
    /// Optical centre (world).
    pub eye: [f32; 3],
    /// Camera +x (image right) in world coordinates.
    pub right: [f32; 3],
    /// Camera +y (image down) in world coordinates.
    pub down: [f32; 3],
    /// Camera +z (optical axis) in world coordinates.
    pub forward: [f32; 3],
}

impl CameraPose {
    /// World point to camera frame (x right, y down, z forward).
    #[inline]
    pub fn world_to_camera(&self, p: [f32; 3]) -> [f32; 3] {
        let d = sub(p, self.eye);
        [dot(d, self.right), dot(d, self.down), dot(d, self.forward)]
    }

    /// Camera-frame point to world.
    #[inline]
    pub fn camera_to_world(&self, c: [f32; 3]) -> [f32; 3] {
        let mut w = self.eye;
        for (k, wk) in w.iter_mut().enumerate() {
            *wk += self.right[k] * c[0] + self.down[k] * c[1] + self.forward[k] * c[2];
        }
        w
    }
}

/// Default image size of [`Camera::default_pair`].
pub const DEFAULT_WIDTH: u32 = 320;
/// Default image height of [`Camera::default_pair`].
pub const DEFAULT_HEIGHT: u32 = 240;
/// Default vertical field of view in degrees.
pub const DEFAULT_FOV_Y_DEG: f32 = 60.0;
/// Point the default cameras look at: slightly above the table so the lifted half stays centred.
pub const DEFAULT_TARGET: [f32; 3] = [0.0, 0.0, 0.03];

impl Camera {
    /// Builds and validates a look-at camera.
    pub fn new(
        intrinsics: CameraIntrinsics,
        eye: [f32; 3],
        target: [f32; 3],
        up: [f32; 3],
    ) -> Result<Self, CameraError> {
        let c = Self { intrinsics, eye, target, up };
        c.validate()?;
        Ok(c)
    }

    /// Checks intrinsics and extrinsics; errors name the field and the allowed range.
    pub fn validate(&self) -> Result<(), CameraError> {
        self.intrinsics.validate()?;
        for (field, v) in [("eye", self.eye), ("target", self.target), ("up", self.up)] {
            if !finite3(v) {
                return Err(cam_err(field, format!("all components must be finite, got {v:?}")));
            }
        }
        let f = sub(self.target, self.eye);
        if norm(f) < 1e-6 {
            return Err(cam_err("target", "must differ from eye by at least 1e-6 m".to_string()));
        }
        let (Some(f), Some(u)) = (normalize(f), normalize(self.up)) else {
            return Err(cam_err("up", format!("must be a non-zero vector, got {:?}", self.up)));
        };
        if norm(cross(f, u)) < 1e-4 {
            return Err(cam_err("up", "must not be parallel to the viewing direction target - eye".to_string()));
        }
        Ok(())
    }

    /// Validated pose (camera axes in the world frame).
    pub fn pose(&self) -> Result<CameraPose, CameraError> {
        self.validate()?;
        // validate() guarantees these normalisations succeed; map to errors anyway (no unwrap).
        let forward = normalize(sub(self.target, self.eye)).ok_or_else(|| cam_err("target", "degenerate"))?;
        let up = normalize(self.up).ok_or_else(|| cam_err("up", "degenerate"))?;
        let right = normalize(cross(forward, up)).ok_or_else(|| cam_err("up", "parallel to view"))?;
        let down = cross(forward, right);
        Ok(CameraPose { eye: self.eye, right, down, forward })
    }

    /// Projects a world point to continuous pixel coordinates and depth; `None` if not in front.
    pub fn project(&self, pose: &CameraPose, p: [f32; 3]) -> Option<[f32; 3]> {
        let c = pose.world_to_camera(p);
        if c[2] <= 1e-6 {
            return None;
        }
        let k = &self.intrinsics;
        Some([k.fx * c[0] / c[2] + k.cx, k.fy * c[1] / c[2] + k.cy, c[2]])
    }

    /// World point seen at pixel `(col, row)` (sampled at the pixel centre) at camera depth `depth`.
    pub fn backproject(&self, pose: &CameraPose, col: u32, row: u32, depth: f32) -> [f32; 3] {
        let k = &self.intrinsics;
        let x = (col as f32 + 0.5 - k.cx) / k.fx * depth;
        let y = (row as f32 + 0.5 - k.cy) / k.fy * depth;
        pose.camera_to_world([x, y, depth])
    }

    /// The default observation pair: two 320x240, 60° vertical-FOV cameras on opposite sides
    /// of the fold line y = 0 (pick corner (-0.1, 0.1), place corner (-0.1, -0.1)).
    ///
    /// Eyes at `(0.20, -0.32, 0.36)` (place side) and `(-0.20, 0.32, 0.36)` (pick side), both
    /// looking at `(0, 0, 0.03)` with z up: about 0.5 m away and 41° above the table, so each
    /// sees the whole 0.2 m flat cloth with margin and the upper half while it is lifted
    /// (up to ~0.15 m). They are offset diagonally rather than placed on the fold line's
    /// ends, because a half rotating about the x axis would be seen edge-on from (±x, 0, z).
    /// The two views cover each other's occlusions (the lifted half hides part of the
    /// bottom from one side only).
    pub fn default_pair() -> [Camera; 2] {
        let k = Self::default_intrinsics();
        [Self::z_up(k, [0.20, -0.32, 0.36], DEFAULT_TARGET), Self::z_up(k, [-0.20, 0.32, 0.36], DEFAULT_TARGET)]
    }

    /// A camera at `eye` looking at `target` with z up (every preset pair's orientation).
    fn z_up(intrinsics: CameraIntrinsics, eye: [f32; 3], target: [f32; 3]) -> Camera {
        Camera { intrinsics, eye, target, up: [0.0, 0.0, 1.0] }
    }

    /// 320x240 intrinsics with a 60° vertical field of view (fx = fy ≈ 207.8 px).
    pub fn default_intrinsics() -> CameraIntrinsics {
        let fy = 0.5 * DEFAULT_HEIGHT as f32 / (0.5 * DEFAULT_FOV_Y_DEG.to_radians()).tan();
        CameraIntrinsics {
            width: DEFAULT_WIDTH,
            height: DEFAULT_HEIGHT,
            fx: fy,
            fy,
            cx: 0.5 * DEFAULT_WIDTH as f32,
            cy: 0.5 * DEFAULT_HEIGHT as f32,
        }
    }

    /// The reference code's planning cameras (SPEC §3) for comparison: 720x720, FOV 60°,
    /// eyes `(0.60, 0, 0.17)` and `(-0.15, 0.2, 0.17)` looking at `(0, 0, 0.17)`.
    /// Note they look horizontally, so the table-level cloth sits low in the image.
    pub fn reference_pair() -> [Camera; 2] {
        let k = Self::square_720();
        let t = [0.0, 0.0, 0.17];
        [Self::z_up(k, [0.60, 0.0, 0.17], t), Self::z_up(k, [-0.15, 0.2, 0.17], t)]
    }

    /// The reference code's data-collection cameras (SPEC §3): 720x720, FOV 60°,
    /// eyes `(0, -0.60, 0.23)` and `(0.4, 0.2, 0.23)` looking at the origin.
    pub fn reference_collection_pair() -> [Camera; 2] {
        let k = Self::square_720();
        [Self::z_up(k, [0.0, -0.60, 0.23], [0.0; 3]), Self::z_up(k, [0.4, 0.2, 0.23], [0.0; 3])]
    }

    fn square_720() -> CameraIntrinsics {
        let f = 360.0 / (30.0f32).to_radians().tan();
        CameraIntrinsics { width: 720, height: 720, fx: f, fy: f, cx: 360.0, cy: 360.0 }
    }
}

#[cfg(test)]
pub(crate) mod test_util;

#[cfg(test)]
mod tests {
    use super::raster::render;
    use super::*;

    fn field_of(e: CameraError) -> &'static str {
        match e {
            CameraError::InvalidCamera { field, .. } => field,
            other => panic!("expected InvalidCamera, got {other:?}"),
        }
    }

    #[test]
    fn bad_camera_parameters_name_the_field() {
        let good = Camera::default_pair()[0];
        assert!(good.validate().is_ok());
        let mut c = good;
        c.intrinsics.width = 0;
        assert_eq!(field_of(c.validate().unwrap_err()), "intrinsics.width");
        c = good;
        c.intrinsics.height = 5000;
        assert_eq!(field_of(c.validate().unwrap_err()), "intrinsics.height");
        c = good;
        c.intrinsics.fx = -1.0;
        assert_eq!(field_of(c.validate().unwrap_err()), "intrinsics.fx");
        c = good;
        c.intrinsics.fy = f32::INFINITY;
        assert_eq!(field_of(c.validate().unwrap_err()), "intrinsics.fy");
        c = good;
        c.intrinsics.cx = f32::NAN;
        assert_eq!(field_of(c.validate().unwrap_err()), "intrinsics.cx");
        c = good;
        c.eye = [f32::NAN, 0.0, 0.0];
        assert_eq!(field_of(c.validate().unwrap_err()), "eye");
        c = good;
        c.target = c.eye;
        assert_eq!(field_of(c.validate().unwrap_err()), "target");
        c = good;
        c.up = [0.0; 3];
        assert_eq!(field_of(c.validate().unwrap_err()), "up");
        c = good;
        c.up = sub(c.target, c.eye);
        assert_eq!(field_of(c.validate().unwrap_err()), "up");
        assert_eq!(field_of(CameraIntrinsics::from_fov_y(320, 240, 0.0).unwrap_err()), "fov_y_deg");
        let msg = {
            let mut c = good;
            c.intrinsics.width = 0;
            c.validate().unwrap_err().to_string()
        };
        assert!(msg.contains("intrinsics.width") && msg.contains("1..=4096"), "{msg}");
        // Rendering with a bad camera reports the same error.
        let mut c = good;
        c.intrinsics.fx = 0.0;
        let cloth = test_util::flat_cloth();
        let err = render(&c, &cloth.scene(None), &RenderOptions::default()).unwrap_err();
        assert_eq!(field_of(err), "intrinsics.fx");
    }

    #[test]
    fn default_cameras_see_whole_cloth_and_lifted_corner() {
        for cam in Camera::default_pair() {
            let pose = cam.pose().unwrap();
            let k = cam.intrinsics;
            for p in [
                [-0.1, -0.1, 0.0],
                [0.1, -0.1, 0.0],
                [0.1, 0.1, 0.0],
                [-0.1, 0.1, 0.0],
                [-0.1, 0.0, 0.15],
                [-0.1, 0.1, 0.1],
            ] {
                let q = cam.project(&pose, p).unwrap();
                let margin = 10.0;
                assert!(
                    q[0] > margin && q[0] < k.width as f32 - margin && q[1] > margin && q[1] < k.height as f32 - margin,
                    "{p:?} -> {q:?}"
                );
            }
        }
        // Opposite sides of the fold line y = 0.
        let [a, b] = Camera::default_pair();
        assert!(a.eye[1] * b.eye[1] < 0.0);
        for c in Camera::reference_pair().iter().chain(Camera::reference_collection_pair().iter()) {
            assert!(c.validate().is_ok());
        }
    }

    #[test]
    fn project_backproject_roundtrip() {
        let cam = Camera::default_pair()[1];
        let pose = cam.pose().unwrap();
        let p = [0.03, -0.02, 0.01];
        let q = cam.project(&pose, p).unwrap();
        // Back-projection samples pixel centres, so undo the half-pixel offset.
        let k = cam.intrinsics;
        let x = (q[0] - k.cx) / k.fx * q[2];
        let y = (q[1] - k.cy) / k.fy * q[2];
        let w = pose.camera_to_world([x, y, q[2]]);
        let err = norm(sub(w, p));
        assert!(err < 1e-5, "{err}");
        // Image up is world up: a higher point projects to a smaller row.
        let hi = cam.project(&pose, [0.0, 0.0, 0.1]).unwrap();
        let lo = cam.project(&pose, [0.0, 0.0, 0.0]).unwrap();
        assert!(hi[1] < lo[1]);
    }
}
