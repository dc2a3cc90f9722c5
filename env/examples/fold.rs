//! Folds the default cloth along the Triangular path and prints what happened.
//!
//! `cargo run --release --example fold -- [elastic] [bending] [substeps]`
use std::time::Instant;

use halffold_env::prelude::*;

fn main() {
    let args: Vec<f32> = std::env::args().skip(1).map(|a| a.parse().expect("a number")).collect();
    let mut config = EnvConfig::default();
    if let Some(e) = args.first() {
        config.cloth.elastic = *e;
    }
    if let Some(b) = args.get(1) {
        config.cloth.bending = *b;
    }
    if let Some(s) = args.get(2) {
        config.sim.substeps = *s as usize;
    }
    if let Some(m) = args.get(3) {
        config.cloth.mass = *m;
    }
    let mut env = HalfFold::new(config).unwrap();
    let t0 = Instant::now();
    env.reset(Some(0), &ResetOptions::default()).unwrap();
    let t_reset = t0.elapsed();
    let (g, p) = (env.gripper(), env.place());
    let apex = [(g[0] + p[0]) / 2.0, (g[1] + p[1]) / 2.0, 0.08];
    let mut waypoints = Vec::new();
    for (a, b) in [(g, apex), (apex, [p[0], p[1], 0.01])] {
        let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let k = (len / 0.03).ceil() as usize;
        for _ in 0..k {
            waypoints.push([d[0] / k as f32, d[1] / k as f32, d[2] / k as f32]);
        }
    }
    let t1 = Instant::now();
    let mut steps = 0;
    for a in &waypoints {
        let o = env.step(*a).unwrap();
        steps += 1;
        if o.terminated {
            break;
        }
    }
    while !env.is_done() {
        env.step([0.0, 0.0, 0.0]).unwrap();
        steps += 1;
    }
    let t_ep = t1.elapsed();
    let pos = env.positions();
    let minz = pos.iter().map(|p| p[2]).fold(f32::INFINITY, f32::min);
    let maxz = pos.iter().map(|p| p[2]).fold(f32::NEG_INFINITY, f32::max);
    println!(
        "actions {steps}, final IoU {:.3} (area {:.3}), max stretch {:.3}, z [{minz:.4}, {maxz:.4}], reset {:.1} ms, episode {:.1} ms",
        env.final_iou().unwrap(), env.iou_area(), env.max_stretch(), t_reset.as_secs_f64() * 1e3, t_ep.as_secs_f64() * 1e3
    );
}
