//! Quick timings: one Triangular episode, one oracle control step at t = 0.
use std::time::Instant;

use halffold_agents::oracle_costs;
use halffold_agents::prelude::*;
use halffold_env::{EnvConfig, FoldGeometry, HalfFold, ResetOptions};

fn main() {
    let mut env = HalfFold::new(EnvConfig::default()).unwrap();
    let t0 = Instant::now();
    let ep = run_episode(&mut env, &mut FixedShape::triangular(), Some(0), &ResetOptions::default()).unwrap();
    let dt = t0.elapsed().as_secs_f64();
    println!(
        "triangular: {} actions, IoU {:.3}, {:.3} s ({:.1} ms/action incl. settle)",
        ep.actions.len(),
        ep.final_iou,
        dt,
        1e3 * dt / ep.actions.len() as f64
    );
    let n: usize = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(100);
    env.reset(Some(0), &ResetOptions::default()).unwrap();
    let g = FoldGeometry::of(&env);
    let mut mppi = Mppi::new(MppiConfig { candidates: n, ..MppiConfig::default() }, g, 0).unwrap();
    let t0 = Instant::now();
    let c = mppi.ask(env.gripper()).unwrap().clone();
    let ask = t0.elapsed().as_secs_f64();
    let steps: usize = c.lengths.iter().sum();
    let t1 = Instant::now();
    let costs = oracle_costs(&env, &c, &CostConfig::default(), &g).unwrap();
    let roll = t1.elapsed().as_secs_f64();
    let a = mppi.tell(&costs).unwrap();
    println!("oracle step t=0: N={n}, {steps} candidate actions, ask {:.2} ms, rollouts {:.2} s ({:.2} ms/action on {} threads), action {a:?}, ess {:.1}, min J {:.3}",
        1e3 * ask, roll, 1e3 * roll / steps as f64, rayon::current_num_threads(), mppi.effective_samples(), costs.iter().cloned().fold(f32::INFINITY, f32::min));
}
