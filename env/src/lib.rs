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
//!
//! The modules are private; what a user names is re-exported here (and the commonest names in
//! the [`prelude`]), so the internals can move without breaking anyone:
//!
//! - the task: [`HalfFold`], its config ([`EnvConfig`] and its parts), [`ResetOptions`],
//!   [`StepOutcome`], [`Snapshot`];
//! - the observed environment every front end uses: [`ObservedEnv`] (the task seen through an
//!   [`ObsSpec`], actions in [-1, 1] units, one [`StepResult`] per call), made from a user's
//!   arguments by [`EnvArgs`] (the one config path), and [`Batch`] of them with autoreset;
//! - the metric: [`fold_iou`], [`fold_iou_area`];
//! - what every agent shares: [`Policy`], [`run_episode`], [`FoldGeometry`] and the step
//!   primitives, the vector helpers in [`math`];
//! - camera observations: [`Perceiver`], [`PerceptionConfig`], [`ObsMode`] and the camera
//!   types a config or an observation holds ([`Camera`], [`PaddedCloud`], ...);
//! - cloth variations: [`Variations`].

mod args;
mod batch;
mod camera;
mod cloth;
mod config;
mod error;
mod fold;
mod hull;
pub mod math;
mod metric;
mod observed;
mod palette;
mod perception;
mod policy;
mod render;
mod solver;
mod task;
mod variation;

pub use args::{reset_options_from_json, EnvArgs, GEOMETRY_FIELDS};
pub use batch::{Batch, BatchStep};
pub use camera::{
    Camera, CameraError, CameraIntrinsics, CameraPose, CloudPoint, FoldLine, InitialSegmentation, LabelNoise,
    PaddedCloud, PolygonFitOptions, RenderOptions, UNLABELLED,
};
pub use cloth::{pants_outline, ClothMesh, Spring, SpringKind};
pub use config::{ClothConfig, EnvConfig, JitterConfig, PoseConfig, RandomizeConfig, SimConfig, TaskConfig, PRESETS};
pub use error::{Error, Result};
pub use fold::{
    actions_along, constrained_action, place_reaching, straight_step, Bounds, FoldGeometry, REACH_TOLERANCE,
};
pub use hull::ConvexHull;
pub use metric::{fold_iou, fold_iou_area, FOLD_IOU_CELL};
pub use observed::{
    ActionsRollout, CameraObs, CameraSpec, ObsSpec, Observation, ObservedEnv, ParticleObs, SpaceBounds, StepInfo,
    StepResult, OBS_MODES, SUCCESS_IOU,
};
pub use palette::{Palette, PALETTE};
pub use perception::{
    CameraImages, CameraObservation, ObsMode, Perceiver, PerceiverState, PerceptionConfig, RgbImage, NOISY_TRACKER,
};
pub use policy::{run_episode, Episode, Policy};
pub use render::{render_particles, ParticleView};
pub use solver::ClothState;
pub use task::{version, HalfFold, PhysicsOverrides, ResetOptions, Snapshot, StepOutcome, ENV_VERSION};
pub use variation::{Variations, PAPER_SIZES};

/// The names most users need.
pub mod prelude {
    pub use crate::{
        fold_iou, run_episode, EnvArgs, EnvConfig, Episode, Error, FoldGeometry, HalfFold, ObsMode, ObsSpec,
        ObservedEnv, Perceiver, PerceptionConfig, Policy, ResetOptions, Snapshot, StepOutcome,
    };
}
