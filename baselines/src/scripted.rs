//! Scripted policies over the simulator: a fixed shape (Triangular and the reference family) and
//! Random (seeded). The [`Policy`] trait and the episode loop they run in are `halffold_env`'s.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use halffold_env::math::sub;
use halffold_env::{constrained_action, straight_step, FoldGeometry, HalfFold, Policy};

use crate::trajectories::{Shape, Split};

/// Follows a fixed [`Shape`] from the gripper's t = 0 position to the place, then (if the
/// episode has not ended) straight-line steps to the place. Each action is the displacement to
/// the next path point from where the gripper actually is, so clipping cannot accumulate.
#[derive(Clone, Debug)]
pub struct FixedShape {
    shape: Shape,
    split: Split,
    path: Vec<[f32; 3]>,
    aim: [f32; 3],
    v: f32,
    next: usize,
}

impl FixedShape {
    /// A policy following `shape`, legs split into steps of at most `v`.
    pub fn new(shape: Shape) -> Self {
        Self::with_split(shape, Split::AtMostV)
    }

    /// The same with a chosen leg split.
    pub fn with_split(shape: Shape, split: Split) -> Self {
        Self { shape, split, path: vec![], aim: [0.0; 3], v: 0.03, next: 0 }
    }

    /// The paper's Triangular baseline: apex at the xy midpoint of pick and place, 0.08 m up.
    pub fn triangular() -> Self {
        Self::new(Shape::TRIANGULAR)
    }

    /// The shape followed.
    pub fn shape(&self) -> Shape {
        self.shape
    }

    /// The planned path of this episode (positions after each action).
    pub fn path(&self) -> &[[f32; 3]] {
        &self.path
    }
}

impl Policy for FixedShape {
    fn reset(&mut self, env: &HalfFold) {
        let g = FoldGeometry::of(env);
        self.path = self.shape.path(&g, self.split);
        self.aim = g.aim;
        self.v = g.action_norm;
        self.next = 0;
    }

    fn act(&mut self, env: &HalfFold) -> [f32; 3] {
        let gripper = env.gripper();
        let action = match self.path.get(self.next) {
            Some(target) => sub(*target, gripper),
            None => straight_step(gripper, self.aim, self.v),
        };
        self.next += 1;
        action
    }

    fn name(&self) -> String {
        self.shape.name()
    }
}

/// The paper's Random baseline: for the first `steps` actions (T = 12) a random direction with
/// cosine ≥ 0 to the pick → place direction, norm v (uniform on that half-sphere, redrawn while
/// it would leave the workspace), then straight-line steps to the place. Seeded per episode.
#[derive(Clone, Debug)]
pub struct RandomPolicy {
    seed: u64,
    episodes: u64,
    steps: usize,
    rng: ChaCha8Rng,
    geometry: Option<FoldGeometry>,
    taken: usize,
}

impl RandomPolicy {
    /// Planned random steps (T) of the paper.
    pub const STEPS: usize = 12;

    /// A Random policy; episode k draws from the stream `(seed, k)`, so runs are reproducible.
    pub fn new(seed: u64) -> Self {
        Self::with_steps(seed, Self::STEPS)
    }

    /// The same with `steps` random actions before the completion.
    pub fn with_steps(seed: u64, steps: usize) -> Self {
        Self { seed, episodes: 0, steps, rng: ChaCha8Rng::seed_from_u64(seed), geometry: None, taken: 0 }
    }

    /// Reseeds: the next episode draws from `seed` itself.
    pub fn reseed(&mut self, seed: u64) {
        self.seed = seed;
        self.episodes = 0;
    }

    /// The same policy whose next episode is episode `k` of its seed's streams (what the
    /// policy's k-th episode would draw): e.g. trajectory k of a dataset, whatever env or
    /// process it runs in.
    pub fn at_episode(mut self, k: u64) -> Self {
        self.episodes = k;
        self
    }
}

impl Policy for RandomPolicy {
    fn reset(&mut self, env: &HalfFold) {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(self.episodes);
        self.rng = rng;
        self.episodes += 1;
        self.geometry = Some(FoldGeometry::of(env));
        self.taken = 0;
    }

    fn act(&mut self, env: &HalfFold) -> [f32; 3] {
        let g = *self.geometry.get_or_insert_with(|| FoldGeometry::of(env));
        let gripper = env.gripper();
        self.taken += 1;
        if self.taken <= self.steps {
            // sigma only sets the scale of a zero-mean draw: the direction is uniform.
            constrained_action(&mut self.rng, [0.0; 3], 1.0, g.direction, g.action_norm, gripper, &g.bounds, 1000)
        } else {
            straight_step(gripper, g.aim, g.action_norm)
        }
    }

    fn name(&self) -> String {
        "random".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use halffold_env::math::{distance, dot, norm};
    use halffold_env::{run_episode, EnvConfig, ResetOptions};

    #[test]
    fn triangular_folds_and_every_step_is_at_most_v() {
        let mut env = HalfFold::new(EnvConfig::default()).unwrap();
        let mut policy = FixedShape::triangular();
        let ep = run_episode(&mut env, &mut policy, Some(0), &ResetOptions::default()).unwrap();
        assert!(ep.final_iou > 0.0 && ep.final_iou <= 1.0);
        for a in &ep.actions {
            assert!(norm(*a) <= 0.03 + 1e-5, "{}", norm(*a));
        }
        assert!(distance(*ep.grippers.last().unwrap(), env.place()) <= env.config().task.place_tolerance + 1e-6);
        // The path followed is the planned one while it lasts.
        for (p, q) in policy.path().iter().zip(&ep.grippers[1..]) {
            assert!(distance(*p, *q) < 1e-5);
        }
    }

    #[test]
    fn random_is_seeded_and_respects_the_constraint() {
        let mut env = HalfFold::new(EnvConfig::default()).unwrap();
        let run = |seed| {
            let mut env = HalfFold::new(EnvConfig::default()).unwrap();
            run_episode(&mut env, &mut RandomPolicy::new(seed), Some(1), &ResetOptions::default()).unwrap()
        };
        let (a, b, c) = (run(5), run(5), run(6));
        assert_eq!(a, b);
        assert_ne!(a.actions, c.actions);
        // Episode k of a policy is the k-th episode of a fresh one.
        let mut env2 = HalfFold::new(EnvConfig::default()).unwrap();
        let mut policy = RandomPolicy::new(5);
        let first = run_episode(&mut env2, &mut policy, Some(1), &ResetOptions::default()).unwrap();
        let second = run_episode(&mut env2, &mut policy, Some(1), &ResetOptions::default()).unwrap();
        let mut jump = RandomPolicy::new(5).at_episode(1);
        assert_eq!(first, a);
        assert_eq!(run_episode(&mut env2, &mut jump, Some(1), &ResetOptions::default()).unwrap(), second);
        let mut policy = RandomPolicy::new(9);
        let ep = run_episode(&mut env, &mut policy, Some(2), &ResetOptions::default()).unwrap();
        let g = FoldGeometry::of(&{
            let mut e = env.clone();
            e.reset(Some(2), &ResetOptions::default()).unwrap();
            e
        });
        for a in ep.actions.iter().take(RandomPolicy::STEPS) {
            assert!((norm(*a) - 0.03).abs() < 1e-5);
            assert!(dot(*a, g.direction) >= 0.0);
        }
    }
}
