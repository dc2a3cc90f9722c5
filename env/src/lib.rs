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

mod batch;
pub mod camera;
mod cloth;
mod config;
mod error;
mod fold;
mod hull;
pub mod math;
mod metric;
pub mod perception;
mod policy;
mod solver;
mod task;
mod variation;

pub use batch::Batch;
pub use cloth::{pants_outline, ClothMesh, Spring, SpringKind};
pub use config::{ClothConfig, EnvConfig, JitterConfig, PoseConfig, RandomizeConfig, SimConfig, TaskConfig, PRESETS};
pub use error::{Error, Result};
pub use fold::{
    actions_along, constrained_action, place_reaching, straight_step, Bounds, FoldGeometry, REACH_TOLERANCE,
};
pub use hull::ConvexHull;
pub use metric::{fold_iou, fold_iou_area, FOLD_IOU_CELL};
pub use perception::{CameraImages, CameraObservation, ObsMode, PerceptionConfig, Perceiver, PerceiverState, RgbImage};
pub use policy::{run_episode, Episode, Policy};
pub use solver::{ClothState, RigidWorld, Solver};
pub use variation::{Variations, PAPER_SIZES};
pub use task::{version, HalfFold, PhysicsOverrides, ResetOptions, Snapshot, StepOutcome, ENV_VERSION};

/// The names most users need.
pub mod prelude {
    pub use crate::{
        fold_iou, run_episode, EnvConfig, Episode, Error, FoldGeometry, HalfFold, Policy, ResetOptions, Snapshot,
        StepOutcome,
    };
}
