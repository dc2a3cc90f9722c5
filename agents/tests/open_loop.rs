//! AdaFold-Oracle-OL plans once, at t = 0, and then executes that plan.

use halffold_agents::prelude::*;
use halffold_baselines::{straight_step, FoldGeometry};
use halffold_env::prelude::*;

/// One episode of `agent`: the actions, the gripper before each action, and the planner's plan
/// and simulated-action count right after the first action.
fn run(agent: &mut OracleAgent, seed: u64) -> (Vec<[f32; 3]>, Vec<[f32; 3]>, Vec<[f32; 3]>, usize) {
    let mut config = EnvConfig::default();
    config.cloth.resolution = 9;
    let mut env = HalfFold::new(config).unwrap();
    env.reset(Some(seed), &ResetOptions::default()).unwrap();
    agent.reset(&env);
    let (mut actions, mut grippers, mut plan, mut simulated) = (vec![], vec![], vec![], 0);
    while !env.is_done() {
        grippers.push(env.gripper());
        let a = agent.act(&env);
        if actions.is_empty() {
            plan = agent.mppi().unwrap().plan().to_vec();
            simulated = agent.simulated_actions();
        }
        actions.push(a);
        env.step(a).unwrap();
    }
    (actions, grippers, plan, simulated)
}

#[test]
fn the_open_loop_oracle_executes_its_t0_plan() {
    let planner = MppiConfig { candidates: 6, horizon: 4, planned_steps: 4, ..MppiConfig::default() };
    let mut ol = OracleAgent::new(MppiConfig { open_loop: true, ..planner }, 5).unwrap();
    let (actions, grippers, plan, simulated) = run(&mut ol, 1);
    assert_eq!(plan.len(), 4, "the t = 0 plan covers the planned steps");
    assert!(actions.len() > 4);
    assert_eq!(&actions[..4], &plan[..], "the first 4 actions are the t = 0 plan, bit for bit");
    assert_eq!(ol.simulated_actions(), simulated, "no rollouts after t = 0: nothing was re-planned");
    // Then straight to the place.
    let mut config = EnvConfig::default();
    config.cloth.resolution = 9;
    let mut env = HalfFold::new(config).unwrap();
    env.reset(Some(1), &ResetOptions::default()).unwrap();
    let g = FoldGeometry::of(&env);
    for k in 4..actions.len() {
        assert_eq!(actions[k], straight_step(grippers[k], g.aim, g.action_norm), "action {k}");
    }

    // The same planner closed-loop starts the same (same t = 0 ask/tell), then re-plans.
    let mut closed = OracleAgent::new(planner, 5).unwrap();
    let (c_actions, _, c_plan, c_simulated) = run(&mut closed, 1);
    assert_eq!(c_plan, plan);
    assert_eq!(c_actions[0], actions[0]);
    assert!(closed.simulated_actions() > c_simulated, "the closed-loop oracle rolls out at every step");
    assert_ne!(&c_actions[1..4], &actions[1..4], "re-planning departs from the t = 0 plan");
}
