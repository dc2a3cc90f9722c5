//! A pre-folded start (`cloth.prefold_x`): the part beyond the line lies mirrored on the rest, one
//! layer up, stays there while it settles, and can be folded; bad lines are refused by name.

use halffold_env::pants_outline;
use halffold_env::prelude::*;

fn refusal(config: EnvConfig) -> String {
    match HalfFold::new(config) {
        Ok(_) => panic!("the config was accepted"),
        Err(err) => err.to_string(),
    }
}

fn pants(prefold_x: Option<f32>) -> EnvConfig {
    let mut config = EnvConfig::default();
    config.cloth.polygon = Some(pants_outline());
    config.cloth.prefold_x = prefold_x;
    config
}

#[test]
fn the_folded_part_lies_mirrored_one_layer_up() {
    let flat = HalfFold::new(pants(None)).unwrap();
    let folded = HalfFold::new(pants(Some(0.0))).unwrap();
    let rest = &folded.mesh().rest;
    let (a, b) = (flat.positions(), folded.positions());
    // The reset's grasp and lift (one action's time) moves the particles a little in both, and the
    // hinge (bending springs across the seam, compressed by the fold) curls up a few of them.
    let near = |u: f32, v: f32| (u - v).abs() < 5e-3;
    let (mut folded_over, mut mirrored, mut kept, mut stayed) = (0, 0, 0, 0);
    for (i, r) in rest.iter().enumerate() {
        if i == folded.pick_index() {
            continue; // grasped and lifted in both
        }
        if r[0] > 0.0 {
            folded_over += 1;
            mirrored += (near(b[i][0], -a[i][0]) && near(b[i][1], a[i][1]) && b[i][2] > a[i][2] + 3e-3) as usize;
        } else {
            kept += 1;
            stayed += (near(b[i][0], a[i][0]) && near(b[i][1], a[i][1])) as usize;
        }
    }
    assert!(folded_over > 100, "the right leg is folded over ({folded_over} particles)");
    // The waist's seam is a hinge (the legs are apart below it): about a quarter of the folded part
    // curls or slides; a flat start would mirror none.
    assert!(mirrored * 3 >= folded_over * 2, "{mirrored} of {folded_over} lie mirrored, one layer up");
    assert!(stayed * 20 >= kept * 19, "{stayed} of {kept} stay where the flat cloth has them");
    assert!(b.iter().all(|p| p[2] < 0.05), "no particle thrown up");
    assert!(b.iter().all(|p| p[0] <= 0.01), "nothing is left right of the seam at reset");
}

#[test]
fn a_prefolded_pair_of_pants_stays_folded_and_folds_again() {
    let mut env = HalfFold::new(pants(Some(0.0))).unwrap();
    env.reset(Some(3), &ResetOptions::default()).unwrap();
    for _ in 0..3 {
        env.step([0.0, 0.0, 0.0]).unwrap();
    }
    // Settling does not unfold it: the top layer stays over the left half.
    let right = env.positions().iter().filter(|p| p[0] > 0.02).count();
    assert!(right < 10, "{right} particles slid right of the seam");
    while !env.is_done() {
        let g = env.gripper();
        let place = env.place();
        let d = [place[0] - g[0], place[1] - g[1], 0.0];
        env.step(d).unwrap();
    }
    let iou = env.final_iou().unwrap();
    assert!(iou > 0.2 && iou <= 1.0, "the layered cloth folds: IoU {iou}");
}

#[test]
fn a_line_outside_the_cloth_or_folding_the_grasp_is_refused() {
    let err = refusal(pants(Some(0.5)));
    assert!(err.contains("cloth.prefold_x") && err.contains("x range"), "{err}");
    let mut config = pants(Some(-0.15));
    assert!(refusal(config.clone()).contains("cloth.prefold_x"));
    config.cloth.prefold_x = Some(-0.095); // the pick corner (x = -0.10) stays, but the place?
    config.task.place = [1.0, -1.0]; // the place corner at x = +0.10 would be folded under
    let err = refusal(config);
    assert!(err.contains("cloth.prefold_x") && err.contains("task.place"), "{err}");
}
