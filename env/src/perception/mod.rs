//! Camera observations of a HalfFold episode: the paper's perception pipeline (SPEC §3) on top
//! of the camera module.
//!
//! A [`Perceiver`] is made at reset from a [`HalfFold`]. It renders the calibrated RGB-D
//! cameras of its [`PerceptionConfig`], back-projects the cloth mask into a point cloud, fits a
//! polygon to the cloth outline (4 vertices for rectangles, 7 for pants), takes the fold segment
//! from the projected pick and place and labels the cloth upper (the part holding the pick, not
//! the place) and bottom: the t = 0 segmentation. Each particle takes the label of the mask it
//! falls in, and from then on an ideal tracker follows particle identity (the renderer's id
//! buffer); a [`LabelNoise`] model stands for tracker errors near the upper/bottom boundary.
//! Every step, [`Perceiver::observe`] produces, for one [`ObsMode`]:
//!
//! * `camera`: the merged, outlier-filtered, voxel-downsampled cloud with per-point labels
//!   (a voxel takes its points' majority label), padded to `max_points` with a validity mask;
//! * `camera_nolabel`: the same cloud without labels (-1), for AdaFold-NL;
//! * `rgbd`: the depth and RGB images of every camera (and the labelled cloud).
//!
//! Only what a camera sees enters the cloud: the bottom layer covered by the fold is absent.
//! The IoU estimate ([`Perceiver::estimated_iou`]) compares the observed upper points with the
//! bottom part of the t = 0 cloud (the bottom half is occluded later, so like the paper the
//! reference is frozen at t = 0); without labels, points are split by the fold line.
//!
//! All randomness (depth noise, label noise) comes from one ChaCha8 stream seeded at
//! construction; the whole state is `Clone + Serialize + Deserialize`, so it can travel with the
//! env snapshot and replays are bit-identical.
//!
//! ```
//! use halffold_env::prelude::*;
//! use halffold_env::{ObsMode, PerceptionConfig, Perceiver};
//! let mut env = HalfFold::new(EnvConfig::default()).unwrap();
//! env.reset(Some(0), &ResetOptions::default()).unwrap();
//! let mut perceiver = Perceiver::new(&env, PerceptionConfig::default(), 0).unwrap();
//! env.step([0.0, -0.02, 0.02]).unwrap();
//! let obs = perceiver.observe(&env, ObsMode::Camera).unwrap();
//! assert_eq!(obs.cloud.points.len(), 1024);
//! assert!((perceiver.estimated_iou() - env.iou()).abs() < 0.2);
//! ```

mod compositor;
mod config;
mod perceiver;

pub use compositor::RgbImage;
pub use config::{ObsMode, PerceptionConfig, NOISY_TRACKER};
pub use perceiver::{CameraImages, CameraObservation, Perceiver, PerceiverState};
