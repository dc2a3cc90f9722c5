//! The half-fold task: reset, step, termination, reward and the final score.

use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::cloth::ClothMesh;
use crate::config::{ClothConfig, EnvConfig, PoseConfig};
use crate::error::{Error, Result};
use crate::hull::ConvexHull;
use crate::math::{self, distance};
use crate::metric::{fold_iou, fold_iou_area, FOLD_IOU_CELL};
use crate::solver::{ClothState, Solver, Workspace};
use crate::variation::Variations;

/// Version of the simulated results: bumped whenever a change of physics changes results.
pub const ENV_VERSION: &str = "HalfFold-v0";

/// Per-episode changes to the physical parameters and the pose (geometry stays fixed, so the
/// observation shapes do too).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ResetOptions {
    /// Overrides of the cloth's physical parameters for this episode.
    pub cloth: PhysicsOverrides,
    /// The pose for this episode (replaces the configured one).
    pub pose: Option<PoseConfig>,
}

/// The physical parameters a reset may change.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhysicsOverrides {
    /// Structural and shear stiffness in N/m.
    pub elastic: Option<f32>,
    /// Bending stiffness in N/m.
    pub bending: Option<f32>,
    /// Total mass in kg.
    pub mass: Option<f32>,
    /// Spring damping in N·s/m.
    pub damping: Option<f32>,
    /// Cloth–cloth friction.
    pub friction: Option<f32>,
    /// Cloth–table friction.
    pub table_friction: Option<f32>,
}

/// What one step reports.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepOutcome {
    /// Change of fold IoU since the previous step.
    pub reward: f32,
    /// Whether the episode ended (placed or out of steps); the fold has then been scored.
    pub terminated: bool,
    /// Fold IoU of the current state.
    pub iou: f32,
    /// The final fold IoU, on the last step.
    pub final_iou: Option<f32>,
    /// Whether the gripper lies outside the convex hull of the flat cloth (grown by 1 mm).
    pub hull_exit: bool,
}

/// The whole episode state: restoring it continues the episode bit-identically.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// [`ENV_VERSION`] and the crate version that made it.
    pub version: String,
    /// The cloth's physical parameters this episode.
    pub cloth: ClothConfig,
    /// The pose this episode.
    pub pose: PoseConfig,
    /// Particles, velocities and the grasp.
    pub state: ClothState,
    /// Gripper position (metres).
    pub gripper: [f32; 3],
    /// Place target (metres).
    pub place: [f32; 3],
    /// Bottom-half positions frozen at t = 0 (the metric's reference).
    pub bottom_reference: Vec<[f32; 3]>,
    /// Convex hull of the flat cloth at t = 0.
    pub hull: ConvexHull,
    /// Actions taken this episode.
    pub step: usize,
    /// Whether the episode has ended.
    pub done: bool,
    /// Fold IoU after the last step.
    pub iou: f32,
    /// Final fold IoU, once scored.
    pub final_iou: Option<f32>,
    /// Largest structural stretch seen this episode.
    pub max_stretch: f32,
    /// The stream that seeds episodes reset without a seed.
    pub seed_stream: ChaCha8Rng,
}

impl Snapshot {
    /// The snapshot as bytes (for pickling).
    pub fn to_bytes(&self) -> Vec<u8> {
        bincode::serialize(self).expect("snapshots always serialise")
    }

    /// A snapshot from [`Snapshot::to_bytes`].
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        bincode::deserialize(bytes).map_err(|e| Error::Parse { what: "snapshot", message: e.to_string() })
    }
}

/// The half-fold environment: one cloth, one gripper, one episode at a time.
///
/// ```
/// use halffold_env::prelude::*;
/// let mut env = HalfFold::new(EnvConfig::default()).unwrap();
/// env.reset(Some(0), &ResetOptions::default()).unwrap();
/// let outcome = env.step([0.0, -0.02, 0.02]).unwrap();
/// assert!(!outcome.terminated);
/// assert_eq!(env.positions().len(), 625);
/// ```
pub struct HalfFold {
    config: EnvConfig,
    mesh: Arc<ClothMesh>,
    labels: Arc<Vec<u8>>,
    pick: usize,
    place_particle: usize,
    solver: Arc<Solver>,
    episode: Snapshot,
    work: Workspace,
    /// Whether a reset has fixed the seed stream (a seed given, or a snapshot restored); until
    /// then a reset without a seed draws one from entropy, as Gymnasium's envs do.
    seeded: bool,
}

impl Clone for HalfFold {
    fn clone(&self) -> Self {
        Self {
            config: self.config.clone(),
            mesh: self.mesh.clone(),
            labels: self.labels.clone(),
            pick: self.pick,
            place_particle: self.place_particle,
            solver: self.solver.clone(),
            episode: self.episode.clone(),
            work: Workspace::default(),
            seeded: self.seeded,
        }
    }
}

impl HalfFold {
    /// A validated environment, reset with seed 0. Its first reset without a seed draws the
    /// seed from entropy (so fresh envs and their clones differ); with a seed, every later reset
    /// without one continues that seed's stream.
    pub fn new(config: EnvConfig) -> Result<Self> {
        config.validate()?;
        let mesh = Arc::new(ClothMesh::build(&config.cloth)?);
        let pick = mesh.nearest_particle(config.task.pick);
        let place_particle = mesh.nearest_particle(config.task.place);
        if pick == place_particle {
            return Err(Error::config("task.place", "selects the same particle as task.pick"));
        }
        if let Some(x) = config.cloth.prefold_x {
            for (what, p) in [("task.pick", pick), ("task.place", place_particle)] {
                if mesh.rest[p][0] > x {
                    return Err(Error::config(
                        "cloth.prefold_x",
                        format!("folds the particle of {what} under: it must lie at x <= prefold_x"),
                    ));
                }
            }
        }
        let labels = Arc::new(upper_labels(&mesh, pick, place_particle));
        let solver = Arc::new(Solver::new(&mesh, &config.cloth, &config.sim));
        let episode = Snapshot {
            version: version(),
            cloth: config.cloth.clone(),
            pose: config.pose.clone(),
            state: ClothState { positions: vec![], velocities: vec![], pinned: None, time: 0.0 },
            gripper: [0.0; 3],
            place: [0.0; 3],
            bottom_reference: vec![],
            hull: ConvexHull { vertices: vec![] },
            step: 0,
            done: true,
            iou: 0.0,
            final_iou: None,
            max_stretch: 1.0,
            seed_stream: ChaCha8Rng::seed_from_u64(0),
        };
        let work = Workspace::default();
        let mut env = Self { config, mesh, labels, pick, place_particle, solver, episode, work, seeded: false };
        env.reset(Some(0), &ResetOptions::default())?;
        env.seeded = false;
        Ok(env)
    }

    /// Starts an episode. With a seed, every random draw of the episode (and of later resets
    /// without a seed) follows from it; without one, the seed is drawn from the previous stream,
    /// or from entropy if no seed was ever given. Rejects a pose or config that puts the grasped
    /// corner or the place outside the workspace (the gripper could not be there).
    pub fn reset(&mut self, seed: Option<u64>, options: &ResetOptions) -> Result<()> {
        let mut stream = match seed {
            Some(s) => ChaCha8Rng::seed_from_u64(s),
            None if !self.seeded => ChaCha8Rng::seed_from_u64(rand::random()),
            None => self.episode.seed_stream.clone(),
        };
        let episode_seed: u64 = stream.random();
        let mut rng = ChaCha8Rng::seed_from_u64(episode_seed);

        let mut cloth = self.config.cloth.clone();
        if let Some(pose) = &options.pose {
            pose.validate("options.pose")?;
        }
        let mut pose = options.pose.clone().unwrap_or_else(|| self.config.pose.clone());
        if self.config.randomize.enabled {
            if let Some(rotation) = Variations::of_randomize(&self.config.randomize).draw(&mut rng, &mut cloth) {
                pose.rotation += rotation;
            }
        }
        let j = &self.config.jitter;
        if j.translation > 0.0 {
            pose.translation[0] += rng.random_range(-j.translation..=j.translation);
            pose.translation[1] += rng.random_range(-j.translation..=j.translation);
        }
        if j.rotation > 0.0 {
            pose.rotation += rng.random_range(-j.rotation..=j.rotation);
        }
        // Jitter and randomised rotations may carry the (valid) pose past +-180 degrees: the same
        // pose, wrapped back; rotations within the range are left bit-identical.
        if pose.rotation > 180.0 {
            pose.rotation -= 360.0;
        } else if pose.rotation < -180.0 {
            pose.rotation += 360.0;
        }
        apply_overrides(&mut cloth, &options.cloth);
        // The config was validated once, by `new`: only what this reset changed is checked.
        if cloth != self.config.cloth {
            cloth.validate()?;
        }
        if pose != self.config.pose {
            pose.validate("pose")?;
        }

        if cloth != self.episode.cloth {
            self.solver = Arc::new(Solver::new(&self.mesh, &cloth, &self.config.sim));
        }
        let radius = self.solver.radius();
        let positions = lay_flat(&self.mesh, &pose, radius, self.config.cloth.prefold_x);
        let place = positions[self.place_particle];
        let grasp = positions[self.pick];
        let lifted = [grasp[0], grasp[1], grasp[2] + self.config.task.lift];
        self.check_reachable(lifted, place, options.pose.is_some())?;
        let n = positions.len();
        let hull = ConvexHull::of(&positions);
        self.episode = Snapshot {
            version: version(),
            cloth,
            pose,
            state: ClothState { positions, velocities: vec![[0.0; 3]; n], pinned: Some(self.pick as u32), time: 0.0 },
            gripper: [0.0; 3],
            place,
            bottom_reference: vec![],
            hull,
            step: 0,
            done: false,
            iou: 0.0,
            final_iou: None,
            max_stretch: 1.0,
            seed_stream: stream,
        };
        // Grasp and lift the corner during one action's time.
        self.move_gripper(grasp, lifted);
        self.episode.gripper = lifted;
        self.episode.bottom_reference = self.bottom_points();
        self.episode.iou = self.iou();
        self.seeded = true;
        Ok(())
    }

    /// Checks that the gripper can be where an episode starts (the lifted grasp) and ends (the
    /// place): inside the workspace, above `task.min_gripper_z`, so that every gripper position
    /// the env reports lies in its observation space.
    fn check_reachable(&self, lifted: [f32; 3], place: [f32; 3], pose_from_options: bool) -> Result<()> {
        let task = &self.config.task;
        let pose = if pose_from_options { "options.pose" } else { "pose" };
        let [wx, wy, wz] = task.workspace;
        for (what, p) in [("grasped corner", lifted), ("place", place)] {
            if !(wx[0] <= p[0] && p[0] <= wx[1] && wy[0] <= p[1] && p[1] <= wy[1]) {
                return Err(Error::config(
                    format!("{pose}.translation"),
                    format!(
                        "puts the {what} at ({:.3}, {:.3}), outside task.workspace (x in [{}, {}], y in [{}, {}])",
                        p[0], p[1], wx[0], wx[1], wy[0], wy[1]
                    ),
                ));
            }
        }
        let z_lo = wz[0].max(task.min_gripper_z);
        if lifted[2] < z_lo {
            return Err(Error::config(
                "task.min_gripper_z",
                format!(
                    "the lifted grasp is at z = {:.4} m, below the gripper's floor {z_lo} m: raise task.lift",
                    lifted[2]
                ),
            ));
        }
        if lifted[2] > wz[1] {
            return Err(Error::config(
                "task.lift",
                format!("lifts the grasp to z = {:.4} m, above task.workspace's top {} m", lifted[2], wz[1]),
            ));
        }
        Ok(())
    }

    /// Applies one gripper displacement (metres). Its norm is capped at `task.action_norm`, and
    /// the target is clipped to the workspace and to `task.min_gripper_z`.
    /// NaN or infinite components are an [`Error::InvalidAction`], an ended episode an
    /// [`Error::EpisodeOver`] (see [`HalfFold::check_action`]).
    pub fn step(&mut self, action: [f32; 3]) -> Result<StepOutcome> {
        self.check_action(action)?;
        Ok(self.step_checked(action))
    }

    /// Whether `action` may be stepped now: finite, and the episode not over. The one check of
    /// an action; [`crate::Batch`] runs it on every env before stepping any.
    pub fn check_action(&self, action: [f32; 3]) -> Result<()> {
        if let Some(index) = action.iter().position(|x| !x.is_finite()) {
            return Err(Error::InvalidAction { index, value: action[index] });
        }
        if self.episode.done {
            return Err(Error::EpisodeOver);
        }
        Ok(())
    }

    /// [`HalfFold::step`] of an action [`HalfFold::check_action`] accepted.
    pub(crate) fn step_checked(&mut self, action: [f32; 3]) -> StepOutcome {
        let target = self.apply_action(action);
        let task = &self.config.task;
        let previous = self.episode.iou;
        let placed = distance(target, self.episode.place) <= task.place_tolerance;
        let terminated = placed || self.episode.step >= task.max_steps;
        if terminated {
            self.release_and_settle();
        }
        let iou = self.iou();
        self.episode.iou = iou;
        // The last step's IoU, after release and settling, is the fold's score.
        let final_iou = terminated.then_some(iou);
        if terminated {
            self.episode.final_iou = final_iou;
            self.episode.done = true;
        }
        StepOutcome { reward: iou - previous, terminated, iou, final_iou, hull_exit: self.hull_exit() }
    }

    /// Moves the gripper like [`HalfFold::step`] but never ends the episode (no release, no
    /// score) and returns the fold IoU after the move: for planners that roll candidates out on
    /// clones and score the state a move leaves, as AdaFold's model predicts it.
    pub fn advance(&mut self, action: [f32; 3]) -> Result<f32> {
        self.check_action(action)?;
        self.apply_action(action);
        self.episode.iou = self.iou();
        Ok(self.episode.iou)
    }

    /// Whether the gripper is within `task.place_tolerance` of the place, where `step` ends the
    /// episode.
    pub fn is_placed(&self) -> bool {
        distance(self.episode.gripper, self.episode.place) <= self.config.task.place_tolerance
    }

    /// Caps and clips a checked action, moves the gripper there and counts the step.
    fn apply_action(&mut self, action: [f32; 3]) -> [f32; 3] {
        let task = &self.config.task;
        let norm = math::norm(action);
        let scale = if norm > task.action_norm { task.action_norm / norm } else { 1.0 };
        let from = self.episode.gripper;
        let mut target = [0.0f32; 3];
        for k in 0..3 {
            let [lo, hi] = task.workspace[k];
            let lo = if k == 2 { lo.max(task.min_gripper_z) } else { lo };
            target[k] = (from[k] + action[k] * scale).clamp(lo, hi);
        }
        self.move_gripper(from, target);
        self.episode.gripper = target;
        self.episode.step += 1;
        target
    }

    fn move_gripper(&mut self, from: [f32; 3], to: [f32; 3]) {
        let steps = self.config.steps_per_action();
        for s in 1..=steps {
            let t = s as f32 / steps as f32;
            let target =
                [from[0] + (to[0] - from[0]) * t, from[1] + (to[1] - from[1]) * t, from[2] + (to[2] - from[2]) * t];
            self.solver.step(&mut self.episode.state, Some(target), &mut self.work);
            self.track_stretch();
        }
    }

    fn release_and_settle(&mut self) {
        self.episode.state.pinned = None;
        let settle = self.config.task.settle_time + self.config.task.action_time;
        let steps = (settle / self.config.sim.dt).round() as usize;
        for _ in 0..steps {
            self.solver.step(&mut self.episode.state, None, &mut self.work);
            self.track_stretch();
        }
    }

    fn track_stretch(&mut self) {
        let s = self.solver.max_stretch(&self.episode.state);
        self.episode.max_stretch = self.episode.max_stretch.max(s);
    }

    /// Fold IoU ([`fold_iou`]) of the current upper half against the frozen bottom half.
    pub fn iou(&self) -> f32 {
        fold_iou(&self.upper_points(), &self.episode.bottom_reference, FOLD_IOU_CELL)
    }

    /// The fold IoU the last reset or step computed (what [`HalfFold::iou`] gives then, without
    /// computing it again).
    pub fn last_iou(&self) -> f32 {
        self.episode.iou
    }

    /// The area-based fold IoU ([`fold_iou_area`]: discs of 0.71 x spacing on a 1 mm grid).
    pub fn iou_area(&self) -> f32 {
        let spacing = self.mesh.spacing[0].max(self.mesh.spacing[1]);
        fold_iou_area(&self.upper_points(), &self.episode.bottom_reference, 0.71 * spacing, 0.001)
    }

    fn upper_points(&self) -> Vec<[f32; 3]> {
        self.points_labelled(1)
    }

    fn bottom_points(&self) -> Vec<[f32; 3]> {
        self.points_labelled(0)
    }

    fn points_labelled(&self, label: u8) -> Vec<[f32; 3]> {
        self.episode
            .state
            .positions
            .iter()
            .zip(self.labels.iter())
            .filter(|(_, l)| **l == label)
            .map(|(p, _)| *p)
            .collect()
    }

    /// Whether the gripper's xy lies outside the flat cloth's convex hull grown by 1 mm.
    pub fn hull_exit(&self) -> bool {
        let g = self.episode.gripper;
        !self.episode.hull.contains([g[0], g[1]], 0.001)
    }

    /// Particle positions (metres), in a fixed order.
    pub fn positions(&self) -> &[[f32; 3]] {
        &self.episode.state.positions
    }

    /// Particle velocities (m/s).
    pub fn velocities(&self) -> &[[f32; 3]] {
        &self.episode.state.velocities
    }

    /// Per-particle label: 1 upper (the half that is folded), 0 bottom.
    pub fn labels(&self) -> &[u8] {
        &self.labels
    }

    /// Bottom-half positions frozen at t = 0.
    pub fn bottom_reference(&self) -> &[[f32; 3]] {
        &self.episode.bottom_reference
    }

    /// Gripper position (metres).
    pub fn gripper(&self) -> [f32; 3] {
        self.episode.gripper
    }

    /// Place target (metres).
    pub fn place(&self) -> [f32; 3] {
        self.episode.place
    }

    /// The grasped particle's index.
    pub fn pick_index(&self) -> usize {
        self.pick
    }

    /// Actions taken this episode.
    pub fn step_index(&self) -> usize {
        self.episode.step
    }

    /// Whether the episode has ended.
    pub fn is_done(&self) -> bool {
        self.episode.done
    }

    /// The final fold IoU, once the episode has ended.
    pub fn final_iou(&self) -> Option<f32> {
        self.episode.final_iou
    }

    /// Largest structural spring stretch (length / rest length) seen this episode.
    pub fn max_stretch(&self) -> f32 {
        self.episode.max_stretch
    }

    /// Convex hull of the flat cloth at t = 0.
    pub fn hull(&self) -> &ConvexHull {
        &self.episode.hull
    }

    /// The cloth mesh (rest layout, springs, triangles).
    pub fn mesh(&self) -> &ClothMesh {
        &self.mesh
    }

    /// The configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// The cloth parameters of this episode (after randomisation and overrides).
    pub fn episode_cloth(&self) -> &ClothConfig {
        &self.episode.cloth
    }

    /// Contact radius of a particle (metres).
    pub fn particle_radius(&self) -> f32 {
        self.solver.radius()
    }

    /// The whole episode state.
    pub fn snapshot(&self) -> Snapshot {
        self.episode.clone()
    }

    /// Restores a snapshot of an environment with the same config: the episode continues
    /// bit-identically from there.
    pub fn restore(&mut self, snapshot: &Snapshot) -> Result<()> {
        if snapshot.version != version() {
            return Err(Error::InvalidSnapshot(format!("made by {}, this is {}", snapshot.version, version())));
        }
        if snapshot.state.positions.len() != self.mesh.len() {
            return Err(Error::InvalidSnapshot(format!(
                "holds {} particles, this cloth has {}",
                snapshot.state.positions.len(),
                self.mesh.len()
            )));
        }
        if snapshot.cloth != self.episode.cloth {
            self.solver = Arc::new(Solver::new(&self.mesh, &snapshot.cloth, &self.config.sim));
        }
        self.episode = snapshot.clone();
        self.seeded = true;
        Ok(())
    }
}

/// The version string carried by results and snapshots.
pub fn version() -> String {
    format!("{ENV_VERSION}/halffold-env {}", env!("CARGO_PKG_VERSION"))
}

fn apply_overrides(cloth: &mut ClothConfig, o: &PhysicsOverrides) {
    let set = |field: &mut f32, v: Option<f32>| {
        if let Some(v) = v {
            *field = v;
        }
    };
    set(&mut cloth.elastic, o.elastic);
    set(&mut cloth.bending, o.bending);
    set(&mut cloth.mass, o.mass);
    set(&mut cloth.damping, o.damping);
    set(&mut cloth.friction, o.friction);
    set(&mut cloth.table_friction, o.table_friction);
}

/// Labels from the geometry: particles strictly on the pick side of the perpendicular bisector
/// of pick and place (in the rest layout) are upper (1), the rest bottom (0).
fn upper_labels(mesh: &ClothMesh, pick: usize, place: usize) -> Vec<u8> {
    let (p, q) = (mesh.rest[pick], mesh.rest[place]);
    let mid = [(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0];
    let dir = [p[0] - q[0], p[1] - q[1]];
    let tol = 1e-3 * mesh.spacing[0].min(mesh.spacing[1]) * (dir[0].hypot(dir[1]));
    mesh.rest.iter().map(|r| (((r[0] - mid[0]) * dir[0] + (r[1] - mid[1]) * dir[1]) > tol) as u8).collect()
}

/// The rest layout placed on the table: rotated about z, translated, resting at z = radius. With
/// `prefold_x`, the part beyond that x is mirrored onto the rest, one contact diameter (2 radius) up.
fn lay_flat(mesh: &ClothMesh, pose: &PoseConfig, radius: f32, prefold_x: Option<f32>) -> Vec<[f32; 3]> {
    // libm keeps the pose bit-identical across platforms.
    let angle = pose.rotation.to_radians();
    let (s, c) = (libm::sinf(angle), libm::cosf(angle));
    mesh.rest
        .iter()
        .map(|r| {
            let (x, z) = match prefold_x {
                Some(a) if r[0] > a => (2.0 * a - r[0], 3.0 * radius),
                _ => (r[0], radius),
            };
            [c * x - s * r[1] + pose.translation[0], s * x + c * r[1] + pose.translation[1], z]
        })
        .collect()
}
