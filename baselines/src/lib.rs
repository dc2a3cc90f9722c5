//! # halffold-baselines
//!
//! The scripted policies of the AdaFold paper (SPEC §4) over the HalfFold simulator:
//! Triangular, Random and the reference code's family of fixed shapes (linear, trapezoidal and
//! 3-D arcs, with their grid-search parameters). The [`Policy`] trait, the episode loop and
//! the fold geometry every agent shares live in `halffold_env` (re-exported here).
//!
//! ```
//! use halffold_baselines::prelude::*;
//! use halffold_env::{EnvConfig, HalfFold, ResetOptions};
//! let mut env = HalfFold::new(EnvConfig::default()).unwrap();
//! let episode = run_episode(&mut env, &mut FixedShape::triangular(), Some(0), &ResetOptions::default()).unwrap();
//! assert!(episode.final_iou > 0.0);
//! ```
#![warn(missing_docs)]

mod scripted;
pub mod trajectories;

pub use halffold_env::{
    actions_along, constrained_action, place_reaching, run_episode, straight_step, Bounds, Episode, FoldGeometry,
    Policy, REACH_TOLERANCE,
};
pub use scripted::{FixedShape, RandomPolicy};
pub use trajectories::{interpolate, reference_grid, Shape, Split, TRIANGULAR_HEIGHT};

/// The names most users need.
pub mod prelude {
    pub use crate::{run_episode, Episode, FixedShape, FoldGeometry, Policy, RandomPolicy, Shape, Split};
}
