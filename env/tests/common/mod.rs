//! Helpers shared by the env crate's tests, examples and benches: the Triangular fold (the
//! scripted policies proper live in `halffold-baselines`, which depends on this crate).
#![allow(dead_code)]

use halffold_env::prelude::*;

/// Displacements from `from` to the apex (xy midpoint of gripper and place at `apex_height`) and
/// on to just above the place, each leg split into equal steps of at most `v`.
pub fn triangular_actions(from: [f32; 3], place: [f32; 3], apex_height: f32, v: f32) -> Vec<[f32; 3]> {
    let apex = [(from[0] + place[0]) / 2.0, (from[1] + place[1]) / 2.0, apex_height];
    let end = [place[0], place[1], 0.01];
    let mut actions = Vec::new();
    for (a, b) in [(from, apex), (apex, end)] {
        let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let k = ((len / v) - 1e-4).ceil().max(1.0) as usize;
        actions.extend(std::iter::repeat_n([d[0] / k as f32, d[1] / k as f32, d[2] / k as f32], k));
    }
    actions
}

/// Runs the Triangular fold to the end of the episode and returns its final IoU.
pub fn fold_triangular(env: &mut HalfFold, seed: u64) -> f32 {
    env.reset(Some(seed), &ResetOptions::default()).unwrap();
    let actions = triangular_actions(env.gripper(), env.place(), 0.08, env.config().task.action_norm);
    for a in actions {
        if env.step(a).unwrap().terminated {
            break;
        }
    }
    while !env.is_done() {
        let (g, p) = (env.gripper(), env.place());
        env.step([p[0] - g[0], p[1] - g[1], p[2] - g[2]]).unwrap();
    }
    env.final_iou().unwrap()
}
