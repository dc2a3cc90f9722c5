//! # halffold-env
//!
//! The HalfFold cloth simulator: a square (or polygon) cloth of particles held together by
//! structural, shear and bending springs, lying on a rapier table, grasped at one corner and
//! folded in half onto the opposite corner. It exposes the task of the AdaFold paper
//! (Longhini et al., RA-L 2024) with its IoU metric, seeded and bit-for-bit reproducible.
//!
//! ```
//! use halffold_env::prelude::*;
//! let mut env = HalfFold::new(EnvConfig::default()).unwrap();
//! env.reset(Some(7), &ResetOptions::default()).unwrap();
//! while !env.is_done() {
//!     // Straight to the place, 3 cm at a time.
//!     let (g, p) = (env.gripper(), env.place());
//!     env.step([p[0] - g[0], p[1] - g[1], 0.0]).unwrap();
//! }
//! assert!(env.final_iou().unwrap() > 0.0);
//! ```
#![warn(missing_docs)]

mod args;
mod batch;
pub mod camera;
mod cloth;
mod config;
mod error;
mod hull;
mod metric;
mod observed;
pub mod perception;
mod solver;
mod task;
mod variation;

pub use args::{reset_options_from_json, EnvArgs, GEOMETRY_FIELDS};
pub use batch::{Batch, BatchStep};
pub use cloth::{pants_outline, point_in_polygon, ClothMesh, Spring, SpringKind};
pub use config::{ClothConfig, EnvConfig, JitterConfig, PoseConfig, RandomizeConfig, SimConfig, TaskConfig, PRESETS};
pub use error::{Error, Result};
pub use hull::ConvexHull;
pub use observed::{
    CameraObs, CameraSpec, ObsSpec, Observation, ObservedEnv, ParticleObs, SpaceBounds, StepInfo, StepResult, OBS_MODES, SUCCESS_IOU,
};
pub use metric::{fold_iou, fold_iou_area, FOLD_IOU_CELL};
pub use perception::{CameraImages, CameraObservation, ObsMode, PerceptionConfig, Perceiver, PerceiverState, RgbImage};
pub use solver::{ClothState, RigidWorld, Solver};
pub use variation::{Variations, PAPER_SIZES};
pub use task::{version, HalfFold, PhysicsOverrides, ResetOptions, Snapshot, StepOutcome, ENV_VERSION};

/// The names most users need.
pub mod prelude {
    pub use crate::{fold_iou, EnvArgs, EnvConfig, Error, HalfFold, ObsSpec, ObservedEnv, ResetOptions, Snapshot, StepOutcome};
}
