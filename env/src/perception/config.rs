//! The settings of the camera observation: [`ObsMode`] and [`PerceptionConfig`], validated
//! field by field.

use serde::{Deserialize, Serialize};

use crate::camera::{Camera, CameraError, LabelNoise, Pipeline, PolygonFitOptions, RenderOptions};
use crate::error::{Error, Result};

/// What the agent observes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ObsMode {
    /// The labelled point cloud (AdaFold).
    #[serde(rename = "camera")]
    Camera,
    /// The same cloud without labels (AdaFold-NL).
    #[serde(rename = "camera_nolabel")]
    CameraNoLabel,
    /// Depth and RGB images of every camera (plus the labelled cloud).
    #[serde(rename = "rgbd")]
    Rgbd,
}

impl ObsMode {
    /// Every camera mode.
    pub const ALL: [ObsMode; 3] = [ObsMode::Camera, ObsMode::CameraNoLabel, ObsMode::Rgbd];

    /// The mode's name as `obs_mode` spells it.
    pub fn name(self) -> &'static str {
        match self {
            ObsMode::Camera => "camera",
            ObsMode::CameraNoLabel => "camera_nolabel",
            ObsMode::Rgbd => "rgbd",
        }
    }

    /// Parses `camera`, `camera_nolabel` or `rgbd`.
    pub fn parse(name: &str) -> Result<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name).ok_or_else(|| {
            Error::config("obs_mode", format!("must be one of camera, camera_nolabel, rgbd; got {name:?}"))
        })
    }

    /// Whether the cloud carries labels in this mode.
    pub fn labelled(self) -> bool {
        !matches!(self, ObsMode::CameraNoLabel)
    }
}

/// The tracker-error model of the "noisy tracker" results: within 2 cm of the upper/bottom
/// boundary, 30% of the particles take the wrong label in each observation.
pub const NOISY_TRACKER: LabelNoise = LabelNoise { boundary_distance: 0.02, flip_probability: 0.3 };

/// Settings of the camera observation. Missing fields take their defaults, unknown fields are
/// errors and [`PerceptionConfig::validate`] names the first field out of range
/// (`perception.<field>`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PerceptionConfig {
    /// Calibrated cameras, 1 to 8 (default [`Camera::default_pair`]: two 320x240, 60° cameras on
    /// opposite sides of the fold line, index 0 on the place side = "front", 1 on the pick side
    /// = "back").
    pub cameras: Vec<Camera>,
    /// Voxel side of the downsampling in metres, [0, 0.1] (default 0.008; 0 keeps every pixel).
    pub voxel_size: f32,
    /// Standard deviation of Gaussian depth noise in metres, [0, 0.05] (default 0): along each
    /// pixel's ray, in the cloud and in the `rgbd` depth images alike.
    pub depth_noise_std: f32,
    /// Neighbour radius of the outlier filter in metres, (0, 0.1] (default 0.01).
    pub outlier_radius: f32,
    /// Points with fewer neighbours within `outlier_radius` are dropped, 0..=64 (default 4; 0
    /// disables the filter).
    pub outlier_min_neighbours: usize,
    /// Size of the padded cloud, 1..=65536 (default 1024). Larger clouds keep an evenly strided
    /// subset and report the rest in [`CameraObservation::dropped`](crate::CameraObservation::dropped).
    pub max_points: usize,
    /// Tracker errors (default `None`: the ideal tracker). See [`NOISY_TRACKER`].
    pub label_noise: Option<LabelNoise>,
    /// Vertices of the t = 0 polygon fit, 3..=64 (default `None`: the number of vertices of the
    /// cloth's outline, i.e. 7 for pants, and 4 for rectangles).
    pub polygon_vertices: Option<usize>,
    /// Options of the polygon fit (`cell` in (0, 0.05] m, `closing` 0..=16 cells).
    pub polygon_fit: PolygonFitOptions,
    /// Renderer options (table extent, gripper radius); `rgb` is set by the mode.
    pub render: RenderOptions,
    /// Cell of the occupancy grid of the IoU estimate in metres, (0, 0.1] (default 0.01, like
    /// the ground-truth metric).
    pub iou_cell: f32,
}

impl Default for PerceptionConfig {
    fn default() -> Self {
        Self {
            cameras: Camera::default_pair().to_vec(),
            voxel_size: 0.008,
            depth_noise_std: 0.0,
            outlier_radius: 0.01,
            outlier_min_neighbours: 4,
            max_points: crate::camera::DEFAULT_MAX_POINTS,
            label_noise: None,
            polygon_vertices: None,
            polygon_fit: PolygonFitOptions::default(),
            render: RenderOptions::default(),
            iou_cell: 0.01,
        }
    }
}

fn range_err(field: &str, v: impl std::fmt::Display, range: &str) -> Error {
    Error::config(format!("perception.{field}"), format!("must be in {range}, got {v}"))
}

fn check_f32(field: &str, v: f32, lo: f32, hi: f32, lo_open: bool) -> Result<()> {
    let ok = v.is_finite() && v <= hi && if lo_open { v > lo } else { v >= lo };
    if ok {
        Ok(())
    } else {
        let range = if lo_open { format!("({lo}, {hi}]") } else { format!("[{lo}, {hi}]") };
        Err(range_err(field, v, &range))
    }
}

/// A camera-module error as the crate's error, the field prefixed by `prefix`.
pub(crate) fn camera_error(prefix: &str, e: CameraError) -> Error {
    match e {
        CameraError::InvalidCamera { field, reason }
        | CameraError::InvalidInput { field, reason }
        | CameraError::InvalidOption { field, reason } => Error::config(format!("{prefix}.{field}"), reason),
    }
}

impl PerceptionConfig {
    /// Largest number of cameras.
    pub const MAX_CAMERAS: usize = 8;

    /// The same settings with only the cameras at `indices` (e.g. `&[0]` = front only).
    pub fn with_cameras(&self, indices: &[usize]) -> Self {
        let mut c = self.clone();
        c.cameras = indices.iter().filter_map(|&i| self.cameras.get(i).copied()).collect();
        c
    }

    /// Parses a JSON config (missing fields default, unknown fields are errors) and validates it.
    pub fn from_json(json: &str) -> Result<Self> {
        let c: Self = serde_json::from_str(json)
            .map_err(|e| Error::Parse { what: "perception config", message: e.to_string() })?;
        c.validate()?;
        Ok(c)
    }

    /// Checks every range; the error names the field, e.g. `perception.cameras[1].intrinsics.fx`.
    pub fn validate(&self) -> Result<()> {
        if self.cameras.is_empty() || self.cameras.len() > Self::MAX_CAMERAS {
            return Err(range_err("cameras", format!("{} cameras", self.cameras.len()), "1..=8 cameras"));
        }
        for (i, cam) in self.cameras.iter().enumerate() {
            cam.validate().map_err(|e| camera_error(&format!("perception.cameras[{i}]"), e))?;
        }
        check_f32("voxel_size", self.voxel_size, 0.0, 0.1, false)?;
        check_f32("depth_noise_std", self.depth_noise_std, 0.0, 0.05, false)?;
        check_f32("outlier_radius", self.outlier_radius, 0.0, 0.1, true)?;
        if self.outlier_min_neighbours > 64 {
            return Err(range_err("outlier_min_neighbours", self.outlier_min_neighbours, "0..=64"));
        }
        if !(1..=65536).contains(&self.max_points) {
            return Err(range_err("max_points", self.max_points, "1..=65536"));
        }
        if let Some(n) = self.label_noise {
            check_f32("label_noise.boundary_distance", n.boundary_distance, 0.0, 1.0, false)?;
            check_f32("label_noise.flip_probability", n.flip_probability, 0.0, 1.0, false)?;
        }
        if let Some(v) = self.polygon_vertices {
            if !(3..=64).contains(&v) {
                return Err(range_err("polygon_vertices", v, "3..=64"));
            }
        }
        check_f32("polygon_fit.cell", self.polygon_fit.cell, 0.0, 0.05, true)?;
        if self.polygon_fit.closing > 16 {
            return Err(range_err("polygon_fit.closing", self.polygon_fit.closing, "0..=16"));
        }
        check_f32("render.table_half_extent", self.render.table_half_extent, 0.0, 10.0, false)?;
        check_f32("render.gripper_radius", self.render.gripper_radius, 0.0, 0.2, true)?;
        check_f32("iou_cell", self.iou_cell, 0.0, 0.1, true)?;
        Ok(())
    }

    pub(super) fn render_options(&self, rgb: bool) -> RenderOptions {
        RenderOptions { rgb, ..self.render }
    }

    /// The capture pipeline these settings describe (colour rendered when `rgb`).
    pub(crate) fn pipeline(&self, rgb: bool) -> Pipeline<'_> {
        Pipeline {
            cameras: &self.cameras,
            render: self.render_options(rgb),
            depth_noise_std: self.depth_noise_std,
            outlier_radius: self.outlier_radius,
            outlier_min_neighbours: self.outlier_min_neighbours,
            voxel_size: self.voxel_size,
        }
    }
}
