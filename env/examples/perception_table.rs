//! The perception table of the AdaFold paper on simulated folds: mean absolute error between the
//! IoU estimated from the camera observation and the ground-truth IoU of the particles, for
//! {no semantics, AdaFold labels} x {front, back, both cameras} x {ideal, noisy tracker}.
//!
//! Folds: the Triangular path and `R` Random trajectories (12 random 3 cm moves with cosine >= 0
//! to place − pick, then straight to the place) on the 9 cloths (elastic, bending) in
//! {20, 60, 100}²; the error is taken at every step (t = 0 included, and the settled final state).
//!
//! `cargo run -p halffold-env --release --example perception_table -- [R=6]`
use std::time::Instant;

use halffold_env::prelude::*;
use halffold_env::{ObsMode, Perceiver, PerceptionConfig, PhysicsOverrides, NOISY_TRACKER};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[path = "../tests/common/mod.rs"]
mod common;

const CAMS: [(&str, &[usize]); 3] = [("Front", &[0]), ("Back", &[1]), ("Both", &[0, 1])];
const TRACKERS: [&str; 2] = ["ideal", "noisy"];

#[derive(Default, Clone, Copy)]
struct Acc {
    sum: f64,
    bias: f64,
    n: usize,
}

impl Acc {
    fn add(&mut self, e: f32) {
        self.sum += e.abs() as f64;
        self.bias += e as f64;
        self.n += 1;
    }
    fn mean(&self) -> f64 {
        self.sum / self.n.max(1) as f64
    }
    fn mean_bias(&self) -> f64 {
        self.bias / self.n.max(1) as f64
    }
}

/// Errors per [camera set][tracker][labels? 1 : 0], over all steps and at the final state.
#[derive(Default)]
struct Table {
    all: [[[Acc; 2]; 2]; 3],
    last: [[[Acc; 2]; 2]; 3],
}

struct Episode<'a> {
    env: &'a mut HalfFold,
    perceivers: Vec<Vec<Perceiver>>,
    table: &'a mut Table,
    obs_time: [f64; 3],
    obs_count: [usize; 3],
    /// Largest cloud (points before padding) and observations that dropped points, Both cameras.
    max_points: usize,
    over: usize,
}

impl Episode<'_> {
    fn record(&mut self, last: bool) {
        let gt = self.env.iou();
        for (c, row) in self.perceivers.iter_mut().enumerate() {
            for (t, p) in row.iter_mut().enumerate() {
                let t0 = Instant::now();
                let obs = p.observe(self.env, ObsMode::Camera).unwrap();
                if t == 0 {
                    self.obs_time[c] += t0.elapsed().as_secs_f64();
                    self.obs_count[c] += 1;
                }
                if c == 2 {
                    self.max_points = self.max_points.max(obs.points);
                    self.over += usize::from(obs.dropped > 0);
                }
                let errs = [p.estimate_iou_nolabel(&obs.cloud) - gt, p.estimate_iou_labelled(&obs.cloud) - gt];
                for (k, e) in errs.into_iter().enumerate() {
                    self.table.all[c][t][k].add(e);
                    if last {
                        self.table.last[c][t][k].add(e);
                    }
                }
            }
        }
    }

    fn step(&mut self, a: [f32; 3]) -> bool {
        let done = self.env.step(a).unwrap().terminated;
        self.record(done);
        done
    }

    fn finish(&mut self) {
        while !self.env.is_done() {
            let (g, p) = (self.env.gripper(), self.env.place());
            self.step([p[0] - g[0], p[1] - g[1], p[2] - g[2]]);
        }
    }
}

fn main() {
    let randoms: u64 = std::env::args().nth(1).map(|a| a.parse().expect("a number of random folds")).unwrap_or(6);
    let base = PerceptionConfig::default();
    let mut env = HalfFold::new(EnvConfig::default()).unwrap();
    let mut table = Table::default();
    let (mut obs_time, mut obs_count) = ([0.0; 3], [0usize; 3]);
    let (mut max_points, mut over) = (0usize, 0usize);
    let mut gt_final = Vec::new();
    let start = Instant::now();
    let mut episodes = 0;
    for elastic in [20.0, 60.0, 100.0] {
        for bending in [20.0, 60.0, 100.0] {
            let opts = ResetOptions {
                cloth: PhysicsOverrides { elastic: Some(elastic), bending: Some(bending), ..Default::default() },
                ..Default::default()
            };
            // Episode 0: Triangular; 1..=R: Random.
            for k in 0..=randoms {
                let seed = 1000 * (elastic as u64) + 10 * (bending as u64) + k;
                env.reset(Some(seed), &opts).unwrap();
                let perceivers: Vec<Vec<Perceiver>> = CAMS
                    .iter()
                    .map(|(_, idx)| {
                        TRACKERS
                            .iter()
                            .map(|tr| {
                                let mut cfg = base.with_cameras(idx);
                                if *tr == "noisy" {
                                    cfg.label_noise = Some(NOISY_TRACKER);
                                }
                                Perceiver::new(&env, cfg, seed).unwrap()
                            })
                            .collect()
                    })
                    .collect();
                let mut ep =
                    Episode { env: &mut env, perceivers, table: &mut table, obs_time, obs_count, max_points, over };
                ep.record(false);
                let v = ep.env.config().task.action_norm;
                if k == 0 {
                    let actions = common::triangular_actions(ep.env.gripper(), ep.env.place(), 0.08, v);
                    for a in actions {
                        if ep.step(a) {
                            break;
                        }
                    }
                } else {
                    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
                    let (g, p) = (ep.env.gripper(), ep.env.place());
                    let dpp = [p[0] - g[0], p[1] - g[1], p[2] - g[2]];
                    for _ in 0..12 {
                        let d = random_direction(&mut rng, dpp);
                        if ep.step([d[0] * v, d[1] * v, d[2] * v]) {
                            break;
                        }
                    }
                }
                ep.finish();
                obs_time = ep.obs_time;
                obs_count = ep.obs_count;
                max_points = ep.max_points;
                over = ep.over;
                gt_final.push(env.final_iou().unwrap());
                episodes += 1;
            }
        }
    }
    let mean_gt = gt_final.iter().sum::<f32>() / gt_final.len() as f32;
    println!(
        "{episodes} folds (9 cloths x (1 Triangular + {randoms} Random)), mean final ground-truth IoU {mean_gt:.3}, {:.1} s",
        start.elapsed().as_secs_f64()
    );
    for (title, acc) in [("every step", &table.all), ("final (settled) state only", &table.last)] {
        println!("\nMAE of the estimated IoU, {title} ({} observations per cell):\n", acc[0][0][0].n);
        println!("| representation | Front | Back | Both |");
        println!("|---|---|---|---|");
        let row = |name: &str, t: usize, k: usize| {
            println!(
                "| {name} | {:.3} | {:.3} | {:.3} |",
                acc[0][t][k].mean(),
                acc[1][t][k].mean(),
                acc[2][t][k].mean()
            );
        };
        row("No semantics (fold-line split)", 0, 0);
        row("AdaFold labels, ideal tracker", 0, 1);
        row("AdaFold labels, noisy tracker", 1, 1);
        println!("| paper: No Semantic | 0.39 | 0.15 | 0.21 |");
        println!("| paper: AdaFold | 0.09 | 0.09 | 0.04 |");
        println!("\nmean signed error (estimate − truth), {title}: no semantics {:+.3} / {:+.3} / {:+.3}, ideal {:+.3} / {:+.3} / {:+.3}, noisy {:+.3} / {:+.3} / {:+.3}",
            acc[0][0][0].mean_bias(), acc[1][0][0].mean_bias(), acc[2][0][0].mean_bias(),
            acc[0][0][1].mean_bias(), acc[1][0][1].mean_bias(), acc[2][0][1].mean_bias(),
            acc[0][1][1].mean_bias(), acc[1][1][1].mean_bias(), acc[2][1][1].mean_bias());
    }
    println!(
        "\nlargest cloud (Both cameras): {max_points} points; observations over max_points = {}: {over}",
        base.max_points
    );
    println!("\nmean time of one labelled observation (ideal tracker):");
    for (c, (name, _)) in CAMS.iter().enumerate() {
        println!("  {name}: {:.2} ms", 1e3 * obs_time[c] / obs_count[c].max(1) as f64);
    }
}

/// A uniformly random unit direction, flipped to have cosine >= 0 with `towards`.
fn random_direction(rng: &mut ChaCha8Rng, towards: [f32; 3]) -> [f32; 3] {
    loop {
        let d = [rng.random_range(-1.0f32..1.0), rng.random_range(-1.0f32..1.0), rng.random_range(-1.0f32..1.0)];
        let n2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        if !(1e-4..=1.0).contains(&n2) {
            continue;
        }
        let n = n2.sqrt();
        let s = if d[0] * towards[0] + d[1] * towards[1] + d[2] * towards[2] < 0.0 { -1.0 } else { 1.0 };
        return [s * d[0] / n, s * d[1] / n, s * d[2] / n];
    }
}
