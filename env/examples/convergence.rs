//! Does the Triangular fold converge with solver effort? Mean final IoU over seeded random
//! cloths (elastic, bending in [20, 100]) at each substep count.
//!
//! `cargo run --release -p halffold-env --example convergence -- [cloths] [mass] [substeps...]`
use halffold_env::prelude::*;

#[path = "../tests/common/mod.rs"]
mod common;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let cloths: u64 = args.first().map(|a| a.parse().unwrap()).unwrap_or(25);
    let mass: f32 = args.get(1).map(|a| a.parse().unwrap()).unwrap_or(EnvConfig::default().cloth.mass);
    let substeps: Vec<usize> =
        if args.len() > 2 { args[2..].iter().map(|a| a.parse().unwrap()).collect() } else { vec![10, 20, 40] };
    let mut previous: Option<Vec<f32>> = None;
    for s in substeps {
        let mut config = EnvConfig::default();
        config.sim.substeps = s;
        config.cloth.mass = mass;
        config.randomize.enabled = true;
        let mut env = HalfFold::new(config).unwrap();
        let ious: Vec<f32> = (0..cloths).map(|seed| common::fold_triangular(&mut env, seed)).collect();
        let mean = ious.iter().sum::<f32>() / ious.len() as f32;
        let change = previous.as_ref().map(|p| {
            let diffs: Vec<f32> = p.iter().zip(&ious).map(|(a, b)| b - a).collect();
            let mean_diff = diffs.iter().sum::<f32>() / diffs.len() as f32;
            let mad = diffs.iter().map(|d| d.abs()).sum::<f32>() / diffs.len() as f32;
            format!(", change of the mean {mean_diff:+.3}, mean |change| per cloth {mad:.3}")
        });
        println!(
            "mass {mass} kg, substeps {s:>3}: mean IoU {mean:.3} over {cloths} cloths{}",
            change.unwrap_or_default()
        );
        previous = Some(ious);
    }
}
