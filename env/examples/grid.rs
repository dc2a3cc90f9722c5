//! The Triangular fold over a grid of cloths: final IoU, largest stretch and time per episode.
//!
//! `cargo run --release -p halffold-env --example grid -- [substeps] [mass] [preset] [damping] [seeds]`
//!
//! With `seeds` > 1, each cell is the mean over that many seeds of a small initial jitter
//! (3 mm, 3 degrees), which averages out the fold's chaotic sensitivity.
use std::time::Instant;

use halffold_env::prelude::*;

#[path = "../tests/common/mod.rs"]
mod common;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let preset = args.get(2).map(String::as_str).unwrap_or("default");
    let mut config = EnvConfig::preset(preset).unwrap();
    if let Some(s) = args.first() {
        config.sim.substeps = s.parse().unwrap();
    }
    if let Some(m) = args.get(1) {
        config.cloth.mass = m.parse().unwrap();
    }
    if let Some(d) = args.get(3) {
        config.cloth.damping = d.parse().unwrap();
    }
    let seeds: u64 = args.get(4).map(|s| s.parse().unwrap()).unwrap_or(1);
    if seeds > 1 {
        config.jitter.translation = 0.003;
        config.jitter.rotation = 3.0;
    }
    let values = [20.0, 60.0, 100.0];
    println!("preset {preset}, substeps {}, mass {} kg", config.sim.substeps, config.cloth.mass);
    println!("elastic \\ bending | {}", values.map(|b| format!("{b:>14}")).join(" "));
    let (mut sum, mut worst_stretch, mut time) = (0.0, 0.0f32, 0.0);
    for e in values {
        let mut row = Vec::new();
        for b in values {
            let mut c = config.clone();
            c.cloth.elastic = e;
            c.cloth.bending = b;
            let mut env = HalfFold::new(c).unwrap();
            let t = Instant::now();
            let iou = (0..seeds).map(|seed| common::fold_triangular(&mut env, seed)).sum::<f32>() / seeds as f32;
            time += t.elapsed().as_secs_f64() / seeds as f64;
            sum += iou;
            worst_stretch = worst_stretch.max(env.max_stretch());
            row.push(format!("{iou:.3} (x{:.2})", env.max_stretch()));
        }
        println!("{e:>17} | {}", row.iter().map(|r| format!("{r:>14}")).collect::<Vec<_>>().join(" "));
    }
    println!("mean IoU {:.3}, worst stretch {worst_stretch:.2}, {:.1} ms per episode", sum / 9.0, time * 1e3 / 9.0);
}
