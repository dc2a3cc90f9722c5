//! The simulator's speed: one action flat and mid-fold, a reset, and a whole Triangular episode,
//! at 25 x 25 and 40 x 40 particles (self-collision on, one thread).
//!
//! `cargo bench -p halffold-env --features bench --bench sim`
use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use halffold_env::prelude::*;

#[path = "../tests/common/mod.rs"]
mod common;

fn env_with(resolution: usize) -> HalfFold {
    let mut config = EnvConfig::default();
    config.cloth.resolution = resolution;
    HalfFold::new(config).unwrap()
}

/// The env after the first `k` Triangular actions (layers in contact by the middle).
fn mid_fold(resolution: usize, k: usize) -> HalfFold {
    let mut env = env_with(resolution);
    let actions = common::triangular_actions(env.gripper(), env.place(), 0.08, 0.03);
    for a in &actions[..k] {
        env.step(*a).unwrap();
    }
    env
}

fn bench(c: &mut Criterion) {
    for n in [25, 40] {
        let mut group = c.benchmark_group(format!("{n}x{n}"));
        group.sample_size(20);
        let flat = env_with(n);
        group.bench_function("action_flat", |b| {
            b.iter_batched(|| flat.clone(), |mut e| e.step([0.0, -0.01, 0.01]).unwrap(), BatchSize::SmallInput)
        });
        let mid = mid_fold(n, 6);
        group.bench_function("action_mid_fold", |b| {
            b.iter_batched(|| mid.clone(), |mut e| e.step([0.0, -0.02, -0.02]).unwrap(), BatchSize::SmallInput)
        });
        group.bench_function("reset", |b| {
            let mut e = flat.clone();
            b.iter(|| e.reset(Some(1), &ResetOptions::default()).unwrap())
        });
        group.bench_function("triangular_episode", |b| {
            let mut e = flat.clone();
            b.iter(|| common::fold_triangular(&mut e, 0))
        });
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
