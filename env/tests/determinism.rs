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
    // Short, randomised episodes, so that 30 steps cross several ends and the batch's autoresets.
    let mut config = EnvConfig::default();
    config.cloth.resolution = 9;
    config.task.max_steps = 4;
    config.randomize.enabled = true;
    let v = config.task.action_norm;
    let env = HalfFold::new(config).unwrap();
    let n = 3;
    let mut batch = Batch::new(env.clone(), n).unwrap();
    let seeds = [Some(0), Some(1), Some(2)];
    batch.reset(&seeds, &ResetOptions::default()).unwrap();
    let mut singles: Vec<HalfFold> = seeds
        .iter()
        .map(|seed| {
            let mut single = env.clone();
            single.reset(*seed, &ResetOptions::default()).unwrap();
            single
        })
        .collect();
    let mut state = 7u64;
    let mut next = move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
    };
    let (mut ends, mut second_episode_steps) = (0, 0);
    for t in 0..30 {
        // Actions in [-1, 1] units: the batch scales them by v, the single envs take metres.
        let acts: Vec<[f32; 3]> = (0..n).map(|_| [next(), next(), next()]).collect();
        let step = batch.step(&acts, true).unwrap();
        for (i, single) in singles.iter_mut().enumerate() {
            let b = batch.envs()[i].task();
            let result = &step.results[i];
            // Autoreset: an env whose episode ended is reset (seedless, continuing its own
            // stream), in the batch and in its single twin alike.
            if single.is_done() {
                assert!(step.reset[i], "env {i} at step {t}: the single env ended, the batch did not reset");
                single.reset(None, &ResetOptions::default()).unwrap();
                assert_eq!((result.reward, result.terminated), (0.0, false), "env {i} at step {t}: reset result");
                assert_eq!(single.episode_cloth(), b.episode_cloth(), "env {i} at step {t}: cloth after reset");
                assert_eq!(result.info.cloth.as_ref(), Some(single.episode_cloth()), "env {i} at step {t}: reset info");
                assert_eq!(bits(single), bits(b), "env {i} at step {t}: state after reset");
                continue;
            }
            assert!(!step.reset[i], "env {i} at step {t}: reset while its episode goes on");
            let a = acts[i];
            let expected = single.step([a[0] * v, a[1] * v, a[2] * v]).unwrap();
            assert_eq!(result.reward.to_bits(), expected.reward.to_bits(), "env {i} at step {t}: reward");
            assert_eq!(result.terminated, expected.terminated, "env {i} at step {t}: terminated");
            assert_eq!(result.info.final_iou, expected.final_iou, "env {i} at step {t}: final IoU");
            assert_eq!(result.info.hull_exit, expected.hull_exit, "env {i} at step {t}: hull exit");
            assert_eq!(bits(single), bits(b), "env {i} at step {t}: particles");
            assert_eq!(single.gripper(), b.gripper(), "env {i} at step {t}: gripper");
            assert_eq!(single.iou().to_bits(), b.iou().to_bits(), "env {i} at step {t}: IoU");
            if single.is_done() {
                ends += 1;
                assert_eq!(
                    single.final_iou().map(f32::to_bits),
                    b.final_iou().map(f32::to_bits),
                    "env {i} at step {t}"
                );
            }
            if ends >= n {
                second_episode_steps += 1;
            }
        }
    }
    assert!(ends >= 2 * n, "only {ends} episodes ended: the test must cross autoresets");
    assert!(second_episode_steps > 0);
    // The three envs ran different episodes (their seeds differ), so comparing them is not vacuous.
    assert_ne!(bits(batch.envs()[0].task()), bits(batch.envs()[1].task()));
}

#[test]
fn seedless_first_resets_draw_distinct_episodes() {
    let mut config = EnvConfig::default();
    config.cloth.resolution = 9;
    config.randomize.enabled = true;
    let mut batch = Batch::new(HalfFold::new(config.clone()).unwrap(), 3).unwrap();
    let results = batch.reset(&[None, None, None], &ResetOptions::default()).unwrap();
    let elastic: Vec<f32> = results.iter().map(|r| r.info.cloth.as_ref().unwrap().elastic).collect();
    assert!(elastic[0] != elastic[1] && elastic[1] != elastic[2], "{elastic:?}");
    // Two fresh single envs differ too; a seeded reset stays reproducible.
    let (mut a, mut b) = (HalfFold::new(config.clone()).unwrap(), HalfFold::new(config).unwrap());
    a.reset(None, &ResetOptions::default()).unwrap();
    b.reset(None, &ResetOptions::default()).unwrap();
    assert_ne!(a.episode_cloth(), b.episode_cloth());
    a.reset(Some(3), &ResetOptions::default()).unwrap();
    b.reset(Some(3), &ResetOptions::default()).unwrap();
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.episode_cloth(), b.episode_cloth());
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
