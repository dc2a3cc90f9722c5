//! One camera observation (two 320x240 views → labelled padded cloud; unlabelled; RGB-D images)
//! against the physics of one action on a flat cloth.
//!
//! `cargo bench -p halffold-env --features bench --bench perception`
use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use halffold_env::prelude::*;
use halffold_env::{ObsMode, Perceiver, PerceptionConfig, NOISY_TRACKER};

fn bench(c: &mut Criterion) {
    let mut env = HalfFold::new(EnvConfig::default()).unwrap();
    env.reset(Some(0), &ResetOptions::default()).unwrap();
    let flat = env.clone();
    let mut g = c.benchmark_group("perception");
    g.sample_size(30).measurement_time(Duration::from_secs(4)).warm_up_time(Duration::from_secs(1));

    g.bench_function("physics_action_flat_cloth", |b| {
        b.iter_batched(|| flat.clone(), |mut e| black_box(e.step([0.0, -0.02, 0.02]).unwrap()), BatchSize::SmallInput)
    });

    g.bench_function("perceiver_new_t0_segmentation", |b| {
        b.iter(|| black_box(Perceiver::new(&flat, PerceptionConfig::default(), 0).unwrap()))
    });

    // Mid-fold: the upper half lifted (three actions towards the apex).
    let mut perceiver = Perceiver::new(&env, PerceptionConfig::default(), 0).unwrap();
    for _ in 0..3 {
        env.step([0.0, -0.02, 0.022]).unwrap();
    }
    for (name, mode) in [
        ("camera_2x320x240", ObsMode::Camera),
        ("camera_nolabel_2x320x240", ObsMode::CameraNoLabel),
        ("rgbd_2x320x240", ObsMode::Rgbd),
    ] {
        g.bench_function(name, |b| b.iter(|| black_box(perceiver.observe(&env, mode).unwrap())));
    }
    let noisy = PerceptionConfig { label_noise: Some(NOISY_TRACKER), depth_noise_std: 0.002, ..Default::default() };
    let mut noisy = Perceiver::new(&flat, noisy, 0).unwrap();
    g.bench_function("camera_noisy_2x320x240", |b| b.iter(|| black_box(noisy.observe(&env, ObsMode::Camera).unwrap())));
    g.bench_function("estimated_iou", |b| b.iter(|| black_box(perceiver.estimated_iou())));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
