//! A misspecified simulator: the true state with another cloth, or noisy start positions.

use halffold_agents::{rollout, Error, Misspecification};
use halffold_baselines::FoldGeometry;
use halffold_env::prelude::*;

/// A small cloth a few steps into its fold, and the geometry of its place.
fn folding() -> (HalfFold, FoldGeometry) {
    let mut config = EnvConfig::default();
    config.cloth.resolution = 9;
    let mut env = HalfFold::new(config).unwrap();
    env.reset(Some(3), &ResetOptions::default()).unwrap();
    for _ in 0..3 {
        env.step([0.0, 0.0, 0.02]).unwrap();
    }
    let g = FoldGeometry::of(&env);
    (env, g)
}

fn end_positions(env: &HalfFold, g: &FoldGeometry) -> (Vec<[f32; 3]>, f32) {
    let mut sim = env.clone();
    let r = rollout(env, &[[0.01, 0.0, 0.01], [0.01, 0.0, 0.0]], g.aim, g.action_norm).unwrap();
    sim.advance([0.01, 0.0, 0.01]).unwrap();
    (sim.positions().to_vec(), r.final_iou)
}

#[test]
fn no_misspecification_is_the_true_simulator() {
    let (env, g) = folding();
    let same = Misspecification::default().apply(&env).unwrap();
    assert_eq!(same.positions(), env.positions());
    assert_eq!(end_positions(&same, &g), end_positions(&env, &g), "bit for bit");
    assert_eq!(same.episode_cloth(), env.episode_cloth());
}

#[test]
fn another_cloth_moves_otherwise_from_the_same_state() {
    let (env, g) = folding();
    let stiff = Misspecification { elastic: Some(100.0), bending: Some(100.0), ..Default::default() };
    let sim = stiff.apply(&env).unwrap();
    assert_eq!(sim.positions(), env.positions(), "the same state");
    assert_eq!((sim.episode_cloth().elastic, sim.episode_cloth().bending), (100.0, 100.0));
    assert_ne!(end_positions(&sim, &g).0, end_positions(&env, &g).0, "another cloth, another motion");
    assert_eq!(env.episode_cloth().elastic, EnvConfig::default().cloth.elastic, "the true env is untouched");
}

#[test]
fn noise_moves_every_free_particle_by_about_its_std() {
    let (env, _) = folding();
    let noisy = Misspecification { noise: 0.001, seed: 7, ..Default::default() };
    let a = noisy.apply(&env).unwrap();
    let b = noisy.apply(&env).unwrap();
    assert_eq!(a.positions(), b.positions(), "seeded");
    let pick = env.pick_index();
    let d: Vec<f32> = env
        .positions()
        .iter()
        .zip(a.positions())
        .map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt())
        .collect();
    assert_eq!(d[pick], 0.0, "the grasped particle stays with the gripper");
    let free: Vec<f32> = d.iter().enumerate().filter(|(i, _)| *i != pick).map(|(_, v)| *v).collect();
    let rms = (free.iter().map(|v| v * v).sum::<f32>() / free.len() as f32).sqrt();
    assert!((rms - 0.001 * 3f32.sqrt()).abs() < 0.0004, "rms {rms}: sqrt(3) sigma");
}

#[test]
fn a_shift_moves_the_free_particles_together() {
    let (env, _) = folding();
    let shifted = Misspecification { shift: 0.002, seed: 1, ..Default::default() }.apply(&env).unwrap();
    let pick = env.pick_index();
    let deltas: Vec<[f32; 3]> = env
        .positions()
        .iter()
        .zip(shifted.positions())
        .enumerate()
        .filter(|(i, _)| *i != pick)
        .map(|(_, (p, q))| [q[0] - p[0], q[1] - p[1], q[2] - p[2]])
        .collect();
    let first = deltas[0];
    assert!(first.iter().any(|d| d.abs() > 1e-5), "it moved: {first:?}");
    for d in &deltas {
        (0..3).for_each(|k| assert!((d[k] - first[k]).abs() < 1e-6, "one offset for all: {d:?} vs {first:?}"));
    }
    assert_eq!(shifted.positions()[pick], env.positions()[pick]);
}

#[test]
fn bad_fields_are_named() {
    let (env, _) = folding();
    for (m, field) in [
        (Misspecification { elastic: Some(0.0), ..Default::default() }, "elastic"),
        (Misspecification { bending: Some(f32::NAN), ..Default::default() }, "bending"),
        (Misspecification { noise: -1e-3, ..Default::default() }, "noise"),
        (Misspecification { noise: 0.5, ..Default::default() }, "noise"),
        (Misspecification { shift: f32::INFINITY, ..Default::default() }, "shift"),
    ] {
        match m.apply(&env) {
            Err(Error::InvalidConfig { field: f, .. }) => assert_eq!(f, field),
            Err(other) => panic!("{m:?}: {other}"),
            Ok(_) => panic!("{m:?} was accepted"),
        }
    }
}
