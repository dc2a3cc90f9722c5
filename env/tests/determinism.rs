//! Bit-identical replays: same seed and actions, snapshots, batches.

mod common;

use halffold_env::prelude::*;
use halffold_env::Batch;

fn bits(env: &HalfFold) -> Vec<u32> {
    env.positions().iter().flatten().map(|v| v.to_bits()).collect()
}

fn actions() -> Vec<[f32; 3]> {
    (0..12).map(|i| [0.004 * (i % 3) as f32, -0.02, if i < 5 { 0.015 } else { -0.012 }]).collect()
}

#[test]
fn same_seed_and_actions_give_identical_particles() {
    let mut config = EnvConfig::default();
    config.jitter.translation = 0.003;
    config.jitter.rotation = 3.0;
    let run = || {
        let mut env = HalfFold::new(config.clone()).unwrap();
        env.reset(Some(42), &ResetOptions::default()).unwrap();
        let mut trace = vec![bits(&env)];
        for a in actions() {
            if env.is_done() {
                break;
            }
            env.step(a).unwrap();
            trace.push(bits(&env));
        }
        trace
    };
    assert_eq!(run(), run());
}

#[test]
fn restoring_a_snapshot_continues_bit_identically() {
    let mut env = HalfFold::new(EnvConfig::default()).unwrap();
    env.reset(Some(3), &ResetOptions::default()).unwrap();
    for a in &actions()[..4] {
        env.step(*a).unwrap();
    }
    let snapshot = env.snapshot();
    let bytes = snapshot.to_bytes();
    let mut continued = Vec::new();
    for a in &actions()[4..] {
        if env.is_done() {
            break;
        }
        env.step(*a).unwrap();
        continued.push(bits(&env));
    }
    // A fresh env, restored from the serialised snapshot.
    let mut other = HalfFold::new(EnvConfig::default()).unwrap();
    other.restore(&Snapshot::from_bytes(&bytes).unwrap()).unwrap();
    let mut replayed = Vec::new();
    for a in &actions()[4..] {
        if other.is_done() {
            break;
        }
        other.step(*a).unwrap();
        replayed.push(bits(&other));
    }
    assert_eq!(continued, replayed);
}

#[test]
fn a_batch_equals_its_single_envs() {
    let env = HalfFold::new(EnvConfig::default()).unwrap();
    let mut batch = Batch::new(env.clone(), 3);
    let seeds = [Some(0), Some(1), Some(2)];
    batch.reset(&seeds, &ResetOptions::default()).unwrap();
    let acts: Vec<[f32; 3]> = (0..3).map(|i| [0.0, -0.02, 0.01 * i as f32]).collect();
    for r in batch.step(&acts) {
        r.unwrap();
    }
    for (i, seed) in seeds.iter().enumerate() {
        let mut single = env.clone();
        single.reset(*seed, &ResetOptions::default()).unwrap();
        single.step(acts[i]).unwrap();
        assert_eq!(bits(&single), bits(&batch.envs()[i]), "env {i}");
    }
}

#[test]
fn reset_without_seed_continues_the_stream() {
    let mut config = EnvConfig::default();
    config.randomize.enabled = true;
    let mut a = HalfFold::new(config.clone()).unwrap();
    let mut b = HalfFold::new(config).unwrap();
    a.reset(Some(9), &ResetOptions::default()).unwrap();
    b.reset(Some(9), &ResetOptions::default()).unwrap();
    a.reset(None, &ResetOptions::default()).unwrap();
    b.reset(None, &ResetOptions::default()).unwrap();
    assert_eq!(a.episode_cloth(), b.episode_cloth());
    let first = a.episode_cloth().clone();
    a.reset(None, &ResetOptions::default()).unwrap();
    assert_ne!(&first, a.episode_cloth(), "each reset draws a new cloth");
    let e = a.episode_cloth().elastic;
    assert!((20.0..=100.0).contains(&e));
}
