//! `advance`, the planners' move: the same motion as `step`, but it never ends the episode.

use halffold_env::prelude::*;

fn bits(env: &HalfFold) -> Vec<u32> {
    env.positions().iter().flatten().map(|v| v.to_bits()).collect()
}

#[test]
fn advance_moves_like_step_until_the_end() {
    let mut stepped = HalfFold::new(EnvConfig::default()).unwrap();
    let mut advanced = stepped.clone();
    for a in [[0.0, -0.02, 0.02], [0.0, -0.03, 0.0], [0.01, -0.02, -0.01]] {
        let outcome = stepped.step(a).unwrap();
        assert!(!outcome.terminated);
        let iou = advanced.advance(a).unwrap();
        assert_eq!(iou.to_bits(), outcome.iou.to_bits());
        assert_eq!(bits(&stepped), bits(&advanced));
    }
}

#[test]
fn advance_reaches_the_place_without_ending_the_episode() {
    let mut env = HalfFold::new(EnvConfig::default()).unwrap();
    for _ in 0..10 {
        let (g, p) = (env.gripper(), env.place());
        env.advance([p[0] - g[0], p[1] - g[1], 0.0]).unwrap();
    }
    assert!(env.is_placed());
    assert!(!env.is_done(), "advance never releases");
    assert!(env.final_iou().is_none());
    // The real step ends it there.
    assert!(env.step([0.0; 3]).unwrap().terminated);
    assert!(matches!(env.advance([0.0; 3]), Err(Error::EpisodeOver)));
}
