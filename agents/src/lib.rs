//! # halffold-agents
//!
//! The planning core of HalfFold: MPPI exactly as in AdaFold (Algorithm 1, Eq. 3), generic over
//! the model that predicts the cloth through an ask/tell interface, the paper's cost as a
//! batched function, and the simulator itself as the oracle model (AdaFold-Oracle).
//!
//! ```
//! use halffold_agents::prelude::*;
//! use halffold_env::{FoldGeometry, Bounds};
//! // A toy model: the cost prefers actions along +x.
//! let bounds = Bounds { lo: [-1.0, -1.0, 0.0], hi: [1.0, 1.0, 1.0] };
//! let g = FoldGeometry::new([0.0, 0.1, 0.05], [0.0, -0.1, 0.01], [0.0, 0.0], 0.03, bounds);
//! let mut mppi = Mppi::new(MppiConfig { candidates: 16, ..MppiConfig::default() }, g, 0).unwrap();
//! let candidates = mppi.ask(g.start).unwrap();
//! let costs: Vec<f32> = (0..candidates.count).map(|n| -candidates.sampled_of(n)[0][0]).collect();
//! let action = mppi.tell(&costs).unwrap();
//! assert!((action.iter().map(|a| a * a).sum::<f32>().sqrt() - 0.03).abs() < 1e-6);
//! ```
#![warn(missing_docs)]

pub mod cost;
mod error;
mod mppi;
mod oracle;
mod sampling;

pub use cost::{batch_cost, CostConfig, CostInputs};
pub use error::{Error, Result};
pub use mppi::{mppi_weights, MeanInit, Mppi, MppiConfig};
pub use oracle::{
    episode_seed, oracle_costs, oracle_costs_counted, rollout, simulate_candidates, Misspecification, OracleAgent,
    Rollout, SimulatedCandidate,
};
pub use sampling::{pack, sample_candidates, Candidates, Row};

/// The names most users need.
pub mod prelude {
    pub use crate::{batch_cost, Candidates, CostConfig, MeanInit, Mppi, MppiConfig, OracleAgent};
    pub use halffold_baselines::{FixedShape, RandomPolicy};
    pub use halffold_env::{run_episode, Policy};
}
