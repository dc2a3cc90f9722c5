//! Headroom of the benchmark: Triangular, Random, the best grid-searched fixed shape and
//! AdaFold-Oracle (MPPI on the true simulator) on the training cloth, and Table I's Random and
//! Triangular rows on 10 random cloths.
//!
//! ```text
//! cargo run -p halffold-agents --release --example headroom -- [options]
//!   --sections LIST     comma-separated: baselines,grid,cloths,oracle (default all)
//!   --candidates N      oracle candidates (default 100)
//!   --oracle-seeds K    oracle folds with jitter (default 10)
//!   --grid-seeds K      jittered folds per shape in the grid search (default 5)
//!   --covariance C      MPPI covariance in (a/v)^2 (default: MppiConfig's)
//!   --open-loop         also run AdaFold-Oracle-OL
//! ```
//! Jitter: translation 3 mm, rotation 3 degrees, so deterministic policies spread over seeds.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use halffold_agents::prelude::*;
use halffold_baselines::{reference_grid, Shape};
use halffold_env::{EnvConfig, HalfFold, PhysicsOverrides, ResetOptions};

struct Args {
    sections: Vec<String>,
    candidates: usize,
    oracle_seeds: u64,
    grid_seeds: u64,
    covariance: Option<f32>,
    open_loop: bool,
}

fn args() -> Args {
    let mut a = Args {
        sections: ["baselines", "grid", "cloths", "oracle"].map(String::from).to_vec(),
        candidates: 100,
        oracle_seeds: 10,
        grid_seeds: 5,
        covariance: None,
        open_loop: false,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().unwrap_or_else(|| panic!("{flag} needs a value"));
        match flag.as_str() {
            "--sections" => a.sections = value().split(',').map(String::from).collect(),
            "--candidates" => a.candidates = value().parse().unwrap(),
            "--oracle-seeds" => a.oracle_seeds = value().parse().unwrap(),
            "--grid-seeds" => a.grid_seeds = value().parse().unwrap(),
            "--covariance" => a.covariance = Some(value().parse().unwrap()),
            "--open-loop" => a.open_loop = true,
            other => panic!("unknown option {other}"),
        }
    }
    a
}

fn config(jitter: bool) -> EnvConfig {
    let mut c = EnvConfig::default();
    c.cloth.elastic = 40.0;
    c.cloth.bending = 60.0;
    if jitter {
        c.jitter.translation = 0.003;
        c.jitter.rotation = 3.0;
    }
    c
}

fn stats(x: &[f32]) -> (f32, f32) {
    let n = x.len() as f32;
    let m = x.iter().sum::<f32>() / n;
    let v = x.iter().map(|a| (a - m).powi(2)).sum::<f32>() / n;
    (m, v.sqrt())
}

fn row(method: &str, setting: &str, x: &[f32]) {
    let (m, s) = stats(x);
    println!(
        "| {method} | {setting} | {} | {m:.3} ± {s:.3} | {:.3} … {:.3} |",
        x.len(),
        x.iter().cloned().fold(f32::INFINITY, f32::min),
        x.iter().cloned().fold(f32::NEG_INFINITY, f32::max)
    );
}

/// Folds with a fresh policy per seed, in parallel over seeds.
fn folds<P: Policy>(
    config: &EnvConfig,
    seeds: &[u64],
    options: &ResetOptions,
    make: impl Fn(u64) -> P + Sync,
) -> Vec<f32> {
    seeds
        .par_iter()
        .map(|&s| {
            let mut env = HalfFold::new(config.clone()).unwrap();
            let mut policy = make(s);
            run_episode(&mut env, &mut policy, Some(s), options).unwrap().final_iou
        })
        .collect()
}

fn main() {
    let a = args();
    let has = |s: &str| a.sections.iter().any(|x| x == s);
    let none = ResetOptions::default();
    let seeds10: Vec<u64> = (0..10).collect();
    let seeds20: Vec<u64> = (0..20).collect();
    let started = Instant::now();
    println!("rayon threads: {}", rayon::current_num_threads());
    println!("| method | setting | folds | final IoU mean ± std | min … max |");
    println!("|---|---|---|---|---|");

    let mut triangular_jitter = vec![];
    if has("baselines") || has("oracle") {
        let t = folds(&config(false), &[0], &none, |_| FixedShape::triangular());
        row("Triangular", "training (40, 60), no jitter", &t);
        triangular_jitter = folds(&config(true), &seeds10, &none, |_| FixedShape::triangular());
        row("Triangular", "training, jitter", &triangular_jitter);
    }
    if has("baselines") {
        let t = folds(&config(false), &[0], &none, |_| {
            FixedShape::with_split(Shape::TRIANGULAR, halffold_baselines::Split::Reference)
        });
        row("Triangular (reference split)", "training, no jitter", &t);
        let r = folds(&config(false), &seeds20, &none, RandomPolicy::new);
        row("Random", "training, no jitter", &r);
        let r = folds(&config(true), &seeds20, &none, RandomPolicy::new);
        row("Random", "training, jitter", &r);
        let s = folds(&config(true), &seeds10, &none, |_| FixedShape::new(Shape::Straight));
        row("Straight", "training, jitter", &s);
    }

    if has("grid") {
        let t0 = Instant::now();
        let grid = reference_grid();
        let gseeds: Vec<u64> = (100..100 + a.grid_seeds).collect();
        let scored: Vec<(Shape, f32, f32)> = grid
            .par_iter()
            .map(|shape| {
                let plain = folds(&config(false), &[0], &none, |_| FixedShape::new(*shape))[0];
                let jit = stats(&folds(&config(true), &gseeds, &none, |_| FixedShape::new(*shape))).0;
                (*shape, plain, jit)
            })
            .collect();
        let mut by_jitter = scored.clone();
        by_jitter.sort_by(|x, y| y.2.total_cmp(&x.2));
        println!();
        println!(
            "grid search: {} shapes x ({} jittered + 1 plain) folds in {:.1} s; top 5 by jittered mean:",
            grid.len(),
            a.grid_seeds,
            t0.elapsed().as_secs_f64()
        );
        for (shape, plain, jit) in by_jitter.iter().take(5) {
            println!("  {:<28} jitter mean {jit:.3}  no jitter {plain:.3}", shape.name());
        }
        let best_plain = scored.iter().max_by(|x, y| x.1.total_cmp(&y.1)).unwrap();
        println!("  best without jitter: {} {:.3}", best_plain.0.name(), best_plain.1);
        let best = by_jitter[0].0;
        println!();
        let b = folds(&config(true), &seeds10, &none, |_| FixedShape::new(best));
        row(&format!("Best fixed shape {}", best.name()), "training, jitter (seeds disjoint from the search)", &b);
        let b = folds(&config(false), &[0], &none, |_| FixedShape::new(best_plain.0));
        row(&format!("Best fixed shape {}", best_plain.0.name()), "training, no jitter", &b);
    }

    if has("cloths") {
        // Ten cloths drawn in [20, 100]^2 (fixed stream), 20 folds each with jitter.
        let mut rng = ChaCha8Rng::seed_from_u64(2024);
        let cloths: Vec<(f32, f32)> =
            (0..10).map(|_| (rng.random_range(20.0..=100.0), rng.random_range(20.0..=100.0))).collect();
        println!();
        println!(
            "cloths (elastic, bending): {}",
            cloths.iter().map(|(e, b)| format!("({e:.0}, {b:.0})")).collect::<Vec<_>>().join(" ")
        );
        let (mut tri, mut rnd, mut tri_plain) = (vec![], vec![], vec![]);
        for (k, (e, b)) in cloths.iter().enumerate() {
            let opts = ResetOptions {
                cloth: PhysicsOverrides { elastic: Some(*e), bending: Some(*b), ..Default::default() },
                pose: None,
            };
            let s20: Vec<u64> = (0..20).map(|s| 1000 * (k as u64 + 1) + s).collect();
            tri_plain.extend(folds(&config(false), &[0], &opts, |_| FixedShape::triangular()));
            tri.extend(folds(&config(true), &s20[..2], &opts, |_| FixedShape::triangular()));
            rnd.extend(folds(&config(false), &s20, &opts, RandomPolicy::new));
        }
        row("Triangular", "10 random cloths, no jitter (1 fold each)", &tri_plain);
        row("Triangular", "10 random cloths, jitter (2 folds each)", &tri);
        row("Random", "10 random cloths, no jitter (20 folds each)", &rnd);
    }

    if has("oracle") {
        let mut mppi = MppiConfig { candidates: a.candidates, ..MppiConfig::default() };
        if let Some(c) = a.covariance {
            mppi.covariance = c;
        }
        println!();
        println!(
            "AdaFold-Oracle: N = {}, H = {}, λ = {}, covariance {} (a/v)^2",
            mppi.candidates, mppi.horizon, mppi.temperature, mppi.covariance
        );
        let modes: Vec<bool> = if a.open_loop { vec![false, true] } else { vec![false] };
        for open_loop in modes {
            let cfg = MppiConfig { open_loop, ..mppi };
            let name = if open_loop { "AdaFold-Oracle-OL" } else { "AdaFold-Oracle" };
            let mut scores = vec![];
            let mut times = vec![];
            for s in 0..a.oracle_seeds {
                let t0 = Instant::now();
                let mut env = HalfFold::new(config(true)).unwrap();
                let mut agent = OracleAgent::new(cfg, s).unwrap();
                let ep = run_episode(&mut env, &mut agent, Some(s), &none).unwrap();
                let dt = t0.elapsed().as_secs_f32();
                println!(
                    "  {name} seed {s}: IoU {:.3} (Triangular {:.3}), {} actions, {} simulated actions, {dt:.1} s",
                    ep.final_iou,
                    triangular_jitter.get(s as usize).copied().unwrap_or(f32::NAN),
                    ep.actions.len(),
                    agent.simulated_actions()
                );
                scores.push(ep.final_iou);
                times.push(dt);
            }
            row(&format!("{name} (N = {})", cfg.candidates), "training, jitter", &scores);
            let (tm, _) = stats(&times);
            println!("  {name}: {tm:.1} s per fold on {} threads", rayon::current_num_threads());
            if !open_loop && !triangular_jitter.is_empty() {
                let k = scores.len().min(triangular_jitter.len());
                let margin = stats(&scores[..k]).0 - stats(&triangular_jitter[..k]).0;
                let wins = (0..k).filter(|&i| scores[i] > triangular_jitter[i]).count();
                println!("  margin over Triangular (same {k} seeds): {margin:+.3}; oracle better on {wins}/{k} seeds");
            }
        }
    }
    println!();
    println!("total {:.1} s", started.elapsed().as_secs_f64());
}
