//! Every setting of the simulator and the task, with its default, its unit and its allowed range.
//!
//! Configs are plain serde data: missing fields take their defaults, unknown fields are errors,
//! and [`EnvConfig::validate`] names the first field out of range. Two presets exist:
//! [`EnvConfig::default`] (HalfFold's realistic cloth) and [`EnvConfig::reference`] (the physical
//! values of the AdaFold reference code, for comparison).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The cloth: geometry, material and contact properties.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ClothConfig {
    /// Extent along the cloth's x axis in metres (default 0.20). For a polygon cloth, ignored
    /// (the polygon's bounding box gives it).
    pub width: f32,
    /// Extent along the cloth's y axis in metres (default 0.20).
    pub height: f32,
    /// Particles along x (default 25; at least 3). Rows along y follow from the square lattice.
    pub resolution: usize,
    /// Optional outline in the cloth frame (metres, counter-clockwise, simple polygon): the cloth
    /// is the square lattice clipped to it. `None` (default): a `width` x `height` rectangle.
    pub polygon: Option<Vec<[f32; 2]>>,
    /// Total mass in kg (default 0.1).
    pub mass: f32,
    /// Stiffness of the structural and shear springs in N/m (PyBullet mass-spring semantics,
    /// default 40; the paper's test cloths span [20, 100]).
    pub elastic: f32,
    /// Stiffness of the bending springs (particles two apart) in N/m (default 60).
    pub bending: f32,
    /// Damping of every spring along its axis, in N·s/m (default 0.02).
    pub damping: f32,
    /// Coulomb friction between cloth layers (default 1.5).
    pub friction: f32,
    /// Coulomb friction between the cloth and the table (default 1.0).
    pub table_friction: f32,
    /// Contact diameter of a particle as a fraction of the lattice spacing (default 0.9): layers
    /// rest this far apart, and it closes the lattice's holes so layers cannot pass through.
    pub thickness: f32,
    /// Self-collision between cloth layers (default true).
    pub self_collision: bool,
    /// A pre-folded start (default `None`: flat): the part of the cloth beyond this x of the
    /// cloth frame (metres) starts folded over onto the rest, mirrored across the line
    /// x = `prefold_x` and one contact diameter up, e.g. the pants with one leg on the other.
    pub prefold_x: Option<f32>,
}

impl ClothConfig {
    /// The flat cloth's bounding box in its own frame, `[[xmin, xmax], [ymin, ymax]]` in metres:
    /// the outline's, or the rectangle's (centred on the origin).
    pub fn bounds(&self) -> [[f64; 2]; 2] {
        match &self.polygon {
            Some(poly) => [0, 1].map(|k| {
                let (lo, hi) = poly
                    .iter()
                    .fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(f64::from(v[k])), hi.max(f64::from(v[k]))));
                [lo, hi]
            }),
            None => [self.width, self.height].map(|side| [-f64::from(side) / 2.0, f64::from(side) / 2.0]),
        }
    }

    /// Checks every field, named `cloth.<field>`; the error names the first one out of range.
    /// The part of [`EnvConfig::validate`] a reset repeats for an episode's own cloth.
    pub fn validate(&self) -> Result<()> {
        let c = self;
        positive("cloth.width", c.width, 10.0)?;
        positive("cloth.height", c.height, 10.0)?;
        if !(3..=200).contains(&c.resolution) {
            return Err(Error::config("cloth.resolution", format!("must be in [3, 200], got {}", c.resolution)));
        }
        if let Some(polygon) = &c.polygon {
            if polygon.len() < 3 {
                return Err(Error::config(
                    "cloth.polygon",
                    format!("needs at least 3 vertices, got {}", polygon.len()),
                ));
            }
            if polygon.iter().flatten().any(|v| !v.is_finite()) {
                return Err(Error::config("cloth.polygon", "vertices must be finite"));
            }
        }
        positive("cloth.mass", c.mass, 100.0)?;
        positive("cloth.elastic", c.elastic, 1e6)?;
        positive("cloth.bending", c.bending, 1e6)?;
        non_negative("cloth.damping", c.damping, 1e3)?;
        non_negative("cloth.friction", c.friction, 10.0)?;
        non_negative("cloth.table_friction", c.table_friction, 10.0)?;
        in_range("cloth.thickness", c.thickness, 0.5, 1.0)?;
        if let Some(x) = c.prefold_x {
            let [lo, hi] = c.bounds()[0];
            if !(x.is_finite() && lo < f64::from(x) && f64::from(x) < hi) {
                return Err(Error::config(
                    "cloth.prefold_x",
                    format!("must lie inside the cloth's x range ({lo:.4}, {hi:.4}), got {x}"),
                ));
            }
        }
        Ok(())
    }

    /// The flat cloth's extent (width, height) in metres: the sides of [`Self::bounds`].
    pub fn extent(&self) -> [f64; 2] {
        self.bounds().map(|[lo, hi]| hi - lo)
    }
}

impl Default for ClothConfig {
    fn default() -> Self {
        Self {
            width: 0.2,
            height: 0.2,
            resolution: 25,
            polygon: None,
            mass: 0.1,
            elastic: 40.0,
            bending: 60.0,
            damping: 0.02,
            friction: 1.5,
            table_friction: 1.0,
            thickness: 0.9,
            self_collision: true,
            prefold_x: None,
        }
    }
}

/// Where the cloth lies on the table at reset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct PoseConfig {
    /// Rotation about the table normal in degrees (default 0; the paper varies ±45).
    pub rotation: f32,
    /// Translation of the cloth's centre on the table in metres (default (0, 0)).
    pub translation: [f32; 2],
}

/// Integration settings of the solver.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Outer time step in seconds (default 0.01): contacts are gathered once per step.
    pub dt: f32,
    /// Solver substeps per step (default 10): one constraint pass each (small-steps XPBD).
    pub substeps: usize,
    /// Gravity along z in m/s² (default -9.81).
    pub gravity: f32,
    /// Air drag on every particle, in 1/s (default 0.5).
    pub air_damping: f32,
}

impl PoseConfig {
    /// Checks the ranges, naming fields under `prefix` (`pose`, `options.pose`).
    pub fn validate(&self, prefix: &str) -> Result<()> {
        in_range(&format!("{prefix}.rotation"), self.rotation, -180.0, 180.0)?;
        for (k, t) in self.translation.iter().enumerate() {
            in_range(&format!("{prefix}.translation[{k}]"), *t, -1.0, 1.0)?;
        }
        Ok(())
    }
}

impl Default for SimConfig {
    fn default() -> Self {
        Self { dt: 0.01, substeps: 10, gravity: -9.81, air_damping: 0.5 }
    }
}

/// The half-fold task: pick, place, actions and the end-of-episode protocol.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TaskConfig {
    /// Grasped corner in units of the cloth's half extents in its own frame (default (-1, 1):
    /// the corner at (-0.1, +0.1) of the default square). The nearest particle is grasped.
    pub pick: [f32; 2],
    /// Place target: the t = 0 position of this cloth-frame corner (default (-1, -1)).
    pub place: [f32; 2],
    /// Largest gripper displacement per action in metres (default 0.03): longer commands are
    /// scaled down to this norm.
    pub action_norm: f32,
    /// Simulated seconds per action (default 0.08).
    pub action_time: f32,
    /// Height the grasped corner is lifted at reset, in metres (default 0.01).
    pub lift: f32,
    /// Lowest gripper height in metres (default 0.01).
    pub min_gripper_z: f32,
    /// The gripper stays inside this box (world frame, metres): [[xmin, xmax], [ymin, ymax],
    /// [zmin, zmax]] (default x, y in [-0.3, 0.3], z up to 0.3).
    pub workspace: [[f32; 2]; 3],
    /// The episode ends once the gripper is this close to the place, in metres (default 0.03).
    pub place_tolerance: f32,
    /// The episode ends after this many actions at the latest (default 25).
    pub max_steps: usize,
    /// Seconds the released cloth settles before the fold is scored (default 0.2); one zero
    /// action (`action_time`) follows, as in the reference code.
    pub settle_time: f32,
}

impl Default for TaskConfig {
    fn default() -> Self {
        Self {
            pick: [-1.0, 1.0],
            place: [-1.0, -1.0],
            action_norm: 0.03,
            action_time: 0.08,
            lift: 0.01,
            min_gripper_z: 0.01,
            workspace: [[-0.3, 0.3], [-0.3, 0.3], [0.01, 0.3]],
            place_tolerance: 0.03,
            max_steps: 25,
            settle_time: 0.2,
        }
    }
}

/// A small random perturbation of the initial state, off by default (as in the paper), so that
/// deterministic policies can also be scored over seeds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct JitterConfig {
    /// Largest translation in metres along x and y (default 0).
    pub translation: f32,
    /// Largest rotation in degrees (default 0).
    pub rotation: f32,
}

/// The paper's variations, drawn per reset when enabled (through the one sampler,
/// [`Variations`](crate::Variations), so the same ranges draw the same values).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RandomizeConfig {
    /// Draw `elastic` and `bending` per reset (default false).
    pub enabled: bool,
    /// Range of `elastic` in N/m (default [20, 100]).
    pub elastic: [f32; 2],
    /// Range of `bending` in N/m (default [20, 100]).
    pub bending: [f32; 2],
    /// Largest rotation in degrees (default 0; the paper's pose variation uses 45).
    pub rotation: f32,
}

impl Default for RandomizeConfig {
    fn default() -> Self {
        Self { enabled: false, elastic: [20.0, 100.0], bending: [20.0, 100.0], rotation: 0.0 }
    }
}

/// The whole environment: cloth, pose, solver and task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct EnvConfig {
    /// The cloth.
    pub cloth: ClothConfig,
    /// Its pose on the table.
    pub pose: PoseConfig,
    /// The solver.
    pub sim: SimConfig,
    /// The task.
    pub task: TaskConfig,
    /// Initial-state jitter (off by default).
    pub jitter: JitterConfig,
    /// Per-reset randomisation of the cloth (off by default).
    pub randomize: RandomizeConfig,
}

/// Names of the presets accepted by [`EnvConfig::preset`].
pub const PRESETS: [&str; 2] = ["default", "reference"];

impl EnvConfig {
    /// The physical values of the AdaFold reference code (SPEC §1): a 0.5 kg cloth, spring
    /// damping 1.5, cloth friction 1.5 and table friction 1.0. At this mass the cloth stretches
    /// like rubber; it is kept for comparison with the paper's numbers.
    pub fn reference() -> Self {
        let mut config = Self::default();
        config.cloth.mass = 0.5;
        config.cloth.damping = 1.5;
        config.cloth.friction = 1.5;
        config.cloth.table_friction = 1.0;
        config.sim.air_damping = 0.0;
        config
    }

    /// A preset by name: `"default"` or `"reference"`.
    pub fn preset(name: &str) -> Result<Self> {
        match name {
            "default" => Ok(Self::default()),
            "reference" => Ok(Self::reference()),
            other => Err(Error::config("preset", format!("must be one of {PRESETS:?}, got {other:?}"))),
        }
    }

    /// Parses a JSON config (missing fields take defaults) and validates it.
    pub fn from_json(json: &str) -> Result<Self> {
        let config: Self =
            serde_json::from_str(json).map_err(|e| Error::Parse { what: "config", message: e.to_string() })?;
        config.validate()?;
        Ok(config)
    }

    /// The config as JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("configs always serialise")
    }

    /// Checks every field; the error names the first one out of range.
    pub fn validate(&self) -> Result<()> {
        self.cloth.validate()?;
        self.pose.validate("pose")?;

        let s = &self.sim;
        in_range("sim.dt", s.dt, 1e-4, 0.05)?;
        if !(1..=200).contains(&s.substeps) {
            return Err(Error::config("sim.substeps", format!("must be in [1, 200], got {}", s.substeps)));
        }
        in_range("sim.gravity", s.gravity, -100.0, 100.0)?;
        non_negative("sim.air_damping", s.air_damping, 100.0)?;

        let t = &self.task;
        for (name, corner) in [("task.pick", t.pick), ("task.place", t.place)] {
            for (k, v) in corner.iter().enumerate() {
                in_range(&format!("{name}[{k}]"), *v, -1.0, 1.0)?;
            }
        }
        if t.pick == t.place {
            return Err(Error::config("task.place", "must differ from task.pick"));
        }
        positive("task.action_norm", t.action_norm, 1.0)?;
        in_range("task.action_time", t.action_time, s.dt, 10.0)?;
        non_negative("task.lift", t.lift, 0.3)?;
        non_negative("task.min_gripper_z", t.min_gripper_z, 1.0)?;
        for (axis, [lo, hi]) in ["x", "y", "z"].iter().zip(t.workspace) {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(Error::config(
                    format!("task.workspace.{axis}"),
                    format!("must be a finite interval [lo, hi] with lo < hi, got [{lo}, {hi}]"),
                ));
            }
        }
        positive("task.place_tolerance", t.place_tolerance, 1.0)?;
        if !(1..=1000).contains(&t.max_steps) {
            return Err(Error::config("task.max_steps", format!("must be in [1, 1000], got {}", t.max_steps)));
        }
        non_negative("task.settle_time", t.settle_time, 10.0)?;

        non_negative("jitter.translation", self.jitter.translation, 0.05)?;
        non_negative("jitter.rotation", self.jitter.rotation, 30.0)?;

        let r = &self.randomize;
        for (name, range) in [("randomize.elastic", r.elastic), ("randomize.bending", r.bending)] {
            crate::variation::check_range(name, range)?;
        }
        non_negative("randomize.rotation", r.rotation, 180.0)?;
        Ok(())
    }

    /// Simulated steps per action.
    pub fn steps_per_action(&self) -> usize {
        ((self.task.action_time / self.sim.dt).round() as usize).max(1)
    }
}

fn in_range(field: &str, value: f32, lo: f32, hi: f32) -> Result<()> {
    if value.is_finite() && lo <= value && value <= hi {
        Ok(())
    } else {
        Err(Error::config(field, format!("must be in [{lo}, {hi}], got {value}")))
    }
}

fn positive(field: &str, value: f32, hi: f32) -> Result<()> {
    if value.is_finite() && 0.0 < value && value <= hi {
        Ok(())
    } else {
        Err(Error::config(field, format!("must be in (0, {hi}], got {value}")))
    }
}

fn non_negative(field: &str, value: f32, hi: f32) -> Result<()> {
    in_range(field, value, 0.0, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_and_presets_are_valid() {
        EnvConfig::default().validate().unwrap();
        EnvConfig::reference().validate().unwrap();
        assert!(EnvConfig::preset("nope").is_err());
    }

    #[test]
    fn bad_values_name_their_field() {
        let cases: Vec<(&str, Box<dyn Fn(&mut EnvConfig)>)> = vec![
            ("cloth.elastic", Box::new(|c| c.cloth.elastic = -1.0)),
            ("cloth.width", Box::new(|c| c.cloth.width = 0.0)),
            ("cloth.resolution", Box::new(|c| c.cloth.resolution = 2)),
            ("task.place", Box::new(|c| c.task.place = c.task.pick)),
            ("cloth.mass", Box::new(|c| c.cloth.mass = f32::NAN)),
            ("sim.dt", Box::new(|c| c.sim.dt = f32::INFINITY)),
        ];
        for (field, mutate) in cases {
            let mut config = EnvConfig::default();
            mutate(&mut config);
            match config.validate() {
                Err(Error::InvalidConfig { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{field}: expected an error, got {other:?}"),
            }
        }
    }

    #[test]
    fn json_rejects_unknown_fields_and_fills_defaults() {
        let config = EnvConfig::from_json(r#"{"cloth": {"elastic": 80}}"#).unwrap();
        assert_eq!(config.cloth.elastic, 80.0);
        assert_eq!(config.cloth.bending, 60.0);
        let err = EnvConfig::from_json(r#"{"cloth": {"elastik": 80}}"#).unwrap_err();
        assert!(err.to_string().contains("elastik"), "{err}");
    }
}
