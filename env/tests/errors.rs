//! Bad input gets a typed error, never a panic or silent garbage.

use halffold_env::prelude::*;

#[test]
fn non_finite_actions_are_errors() {
    let mut env = HalfFold::new(EnvConfig::default()).unwrap();
    for (index, bad) in [(0, f32::NAN), (2, f32::INFINITY), (1, f32::NEG_INFINITY)] {
        let mut a = [0.0; 3];
        a[index] = bad;
        match env.step(a) {
            Err(Error::InvalidAction { index: i, .. }) => assert_eq!(i, index),
            other => panic!("expected InvalidAction, got {other:?}"),
        }
    }
}

#[test]
fn stepping_an_ended_episode_is_an_error() {
    let mut config = EnvConfig::default();
    config.task.max_steps = 2;
    let mut env = HalfFold::new(config).unwrap();
    env.step([0.0; 3]).unwrap();
    assert!(env.step([0.0; 3]).unwrap().terminated);
    assert_eq!(env.step([0.0; 3]).unwrap_err(), Error::EpisodeOver);
}

#[test]
fn invalid_configs_name_the_field() {
    for (json, field) in [
        (r#"{"cloth": {"elastic": -1}}"#, "cloth.elastic"),
        (r#"{"cloth": {"width": 0}}"#, "cloth.width"),
        (r#"{"cloth": {"resolution": 2}}"#, "cloth.resolution"),
        (r#"{"task": {"pick": [-1, -1]}}"#, "task.place"),
    ] {
        match EnvConfig::from_json(json).and_then(HalfFold::new) {
            Err(Error::InvalidConfig { field: f, reason }) => assert_eq!(f, field, "{reason}"),
            Err(other) => panic!("{json}: {other}"),
            Ok(_) => panic!("{json}: accepted"),
        }
    }
}

#[test]
fn reset_overrides_are_validated() {
    let mut env = HalfFold::new(EnvConfig::default()).unwrap();
    let mut options = ResetOptions::default();
    options.cloth.bending = Some(f32::NAN);
    assert!(matches!(env.reset(Some(0), &options), Err(Error::InvalidConfig { .. })));
}
