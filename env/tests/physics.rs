//! Physics checks on whole folds: each asserts a number.

mod common;

use halffold_env::prelude::*;

fn training_env() -> HalfFold {
    HalfFold::new(EnvConfig::default()).unwrap()
}

/// Runs the Triangular fold, calling `check` after every action.
fn fold_with(env: &mut HalfFold, mut check: impl FnMut(&HalfFold)) {
    env.reset(Some(0), &ResetOptions::default()).unwrap();
    let actions = common::triangular_actions(env.gripper(), env.place(), 0.08, 0.03);
    for a in actions {
        let done = env.step(a).unwrap().terminated;
        check(env);
        if done {
            break;
        }
    }
    while !env.is_done() {
        let (g, p) = (env.gripper(), env.place());
        env.step([p[0] - g[0], p[1] - g[1], p[2] - g[2]]).unwrap();
        check(env);
    }
}

#[test]
fn no_particle_sinks_into_the_table() {
    let mut env = training_env();
    let radius = env.particle_radius();
    let mut lowest = f32::INFINITY;
    fold_with(&mut env, |e| {
        for p in e.positions() {
            lowest = lowest.min(p[2] - radius);
        }
    });
    assert!(lowest > -0.001, "a particle's surface sank {:.2} mm into the table", -lowest * 1e3);
}

#[test]
fn the_folded_layer_rests_on_the_bottom_layer() {
    let mut env = training_env();
    fold_with(&mut env, |_| {});
    let spacing = env.mesh().spacing[0];
    let (pos, labels) = (env.positions(), env.labels());
    let mut worst = f32::NEG_INFINITY;
    for (i, p) in pos.iter().enumerate().filter(|(i, _)| labels[*i] == 1) {
        for (j, q) in pos.iter().enumerate().filter(|(j, _)| labels[*j] == 0) {
            let dxy = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
            if dxy < 0.5 * spacing && i != j {
                worst = worst.max(q[2] - p[2]);
            }
        }
    }
    assert!(worst < 0.001, "an upper particle lies {:.2} mm below the bottom layer", worst * 1e3);
}

#[test]
fn friction_holds_the_bottom_half() {
    let mut env = training_env();
    fold_with(&mut env, |_| {});
    let bottom: Vec<_> = env.positions().iter().zip(env.labels()).filter(|(_, l)| **l == 0).map(|(p, _)| *p).collect();
    let reference = env.bottom_reference();
    let drift: f32 =
        bottom.iter().zip(reference).map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()).sum::<f32>()
            / bottom.len() as f32;
    assert!(drift < 0.005, "the bottom half drifted {:.2} mm on average", drift * 1e3);
}

/// The bound on link stretch: 1.5x on the training cloth (measured 1.40), 1.75x over the paper's test
/// range (measured 1.69 at elastic = 20, the softest cloth, where the grasped corner carries the
/// hanging half).
#[test]
fn links_stretch_within_bounds() {
    for (elastic, bound) in [(40.0, 1.5), (20.0, 1.75), (100.0, 1.5)] {
        let mut config = EnvConfig::default();
        config.cloth.elastic = elastic;
        let mut env = HalfFold::new(config).unwrap();
        common::fold_triangular(&mut env, 0);
        assert!(env.max_stretch() <= bound, "elastic {elastic}: stretch {:.3} > {bound}", env.max_stretch());
    }
}

/// Half of the cloth hangs over the table's edge; stiffer bending holds it up.
#[test]
fn stiffer_cloth_sags_less() {
    let mut tips = Vec::new();
    for bending in [20.0, 40.0, 60.0, 100.0] {
        let mut config = EnvConfig::default();
        config.cloth.bending = bending;
        config.pose.translation = [1.0, 0.0];
        config.task.workspace = [[-2.0, 2.0], [-2.0, 2.0], [0.01, 0.3]];
        let mut env = HalfFold::new(config).unwrap();
        for _ in 0..10 {
            env.step([0.0, 0.0, 0.0]).unwrap();
        }
        let tip = env.positions().iter().map(|p| p[2]).fold(f32::INFINITY, f32::min);
        tips.push(tip);
    }
    for w in tips.windows(2) {
        assert!(w[1] > w[0], "sag is not monotonic in bending: lowest points {tips:?}");
    }
    assert!(tips[0] < -0.02, "the overhang does not sag: {tips:?}");
}

#[test]
fn random_actions_never_blow_up() {
    use rayon::prelude::*;
    // 10,000 actions in 8 fixed chunks, each its own seeded stream and reset seeds: the same
    // actions whatever the thread count, on every core (a step takes ~14 ms: 2 minutes on one).
    const CHUNKS: u64 = 8;
    const ACTIONS: usize = 10_000 / CHUNKS as usize;
    (0..CHUNKS).into_par_iter().for_each(|chunk| {
        let mut env = training_env();
        let mut state = 12345u64 + chunk;
        let mut next = || {
            // xorshift: a dependency-free, seeded stream.
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
        };
        let mut seed = chunk * 1000;
        env.reset(Some(seed), &ResetOptions::default()).unwrap();
        for i in 0..ACTIONS {
            if env.is_done() {
                seed += 1;
                env.reset(Some(seed), &ResetOptions::default()).unwrap();
            }
            // Mostly ordinary moves, some far past the cap and the workspace's edges.
            let scale = if i % 10 == 0 { 10.0 } else { 0.04 };
            env.step([next() * scale, next() * scale, next() * scale]).unwrap();
            let g = env.gripper();
            for p in env.positions() {
                assert!(p.iter().all(|c| c.is_finite()), "chunk {chunk}: non-finite position at action {i}");
                let d = ((p[0] - g[0]).powi(2) + (p[1] - g[1]).powi(2) + (p[2] - g[2]).powi(2)).sqrt();
                assert!(d < 0.6, "chunk {chunk}: the cloth exploded at action {i}: a particle {d} m from the gripper");
            }
        }
    });
}

#[test]
fn the_outcome_depends_on_the_cloth() {
    // Triangular on the 9 cloths (elastic, bending) in {20, 60, 100}^2: (final IoU, largest stretch).
    let mut runs = Vec::new();
    for elastic in [20.0, 60.0, 100.0] {
        for bending in [20.0, 60.0, 100.0] {
            let mut config = EnvConfig::default();
            config.cloth.elastic = elastic;
            config.cloth.bending = bending;
            let mut env = HalfFold::new(config).unwrap();
            let iou = common::fold_triangular(&mut env, 0);
            runs.push((elastic, bending, iou, env.max_stretch()));
        }
    }
    let ious: Vec<f32> = runs.iter().map(|r| r.2).collect();
    let (lo, hi) = ious.iter().fold((1.0f32, 0.0f32), |(l, h), v| (l.min(*v), h.max(*v)));
    assert!(hi - lo > 0.05, "Triangular scores nearly the same on every cloth: {runs:?}");
    // Triangular is a mediocre fold on every cloth (0.40 +- 0.02 on random cloths, BENCHMARKS.md):
    // neither the flat cloth's ~0.05 (the half did not turn over) nor a near-perfect fold.
    assert!(ious.iter().all(|v| (0.2..0.65).contains(v)), "Triangular out of its known range: {runs:?}");
    // Stiffer structural springs stretch less under the same path, whatever the bending.
    for b in 0..3 {
        let s: Vec<f32> = (0..3).map(|e| runs[3 * e + b].3).collect();
        assert!(
            s[0] > s[1] && s[1] > s[2],
            "max stretch does not fall with elastic at bending {}: {runs:?}",
            runs[b].1
        );
    }
}
