//! The cloth solver: small-steps XPBD over the cloth's particles and springs, with contacts
//! against rapier colliders (the table) and between cloth layers.
//!
//! Each step of `dt` gathers contact candidates once (rapier's collider shapes for the rigid
//! world, a uniform grid for self-contact), then runs `substeps` substeps of: predict, one
//! Gauss-Seidel pass over the springs (compliance 1/k, so a spring of stiffness k behaves like
//! an implicit mass-spring of the same k), contacts with Coulomb friction, velocity update and
//! spring damping. One pass per substep is what "small steps" XPBD prescribes: it converges to
//! the implicit solution as the substep shrinks, without a tuned iteration count.

use rapier3d::geometry::{ColliderBuilder, ColliderSet};
use rapier3d::math::{Pose, Vec3A, Vector};
use serde::{Deserialize, Serialize};

use crate::cloth::{ClothMesh, SpringKind};
use crate::config::{ClothConfig, SimConfig};

/// The rigid world the cloth lies in: rapier colliders (the table, and room for obstacles).
#[derive(Clone)]
pub struct RigidWorld {
    /// The colliders; their friction is the cloth–collider friction.
    pub colliders: ColliderSet,
}

impl RigidWorld {
    /// A table whose top is the plane z = 0, 2 m x 2 m.
    pub fn table(friction: f32) -> Self {
        let mut colliders = ColliderSet::new();
        colliders.insert(
            ColliderBuilder::cuboid(1.0, 1.0, 0.05).translation(Vector::new(0.0, 0.0, -0.05)).friction(friction),
        );
        Self { colliders }
    }
}

/// A spring as the solver sees it.
#[derive(Clone, Copy, Debug)]
struct SolverSpring {
    a: u32,
    b: u32,
    rest: f32,
    /// XPBD compliance 1/k in m/N.
    compliance: f32,
    structural: bool,
}

/// The constant part of a cloth simulation: springs, masses, settings and the rigid world.
pub struct Solver {
    springs: Vec<SolverSpring>,
    /// Number of particles: every spring index is below it.
    particles: usize,
    /// Rest layout in the cloth frame, to skip self-contacts between lattice neighbours.
    rest: Vec<[f32; 2]>,
    particle_mass: f32,
    radius: f32,
    damping: f32,
    friction: f32,
    self_collision: bool,
    /// Pairs closer than this at rest never collide (they are held apart by springs).
    exclusion: f32,
    dt: f32,
    substeps: usize,
    gravity: f32,
    air_damping: f32,
    rigid: RigidWorld,
}

/// Per-step constants of one spring (they change only when the grasp does).
#[derive(Clone, Copy, Debug, Default)]
struct SpringCoef {
    scale_a: f32,
    scale_b: f32,
    gamma: f32,
}

/// A contact of a particle with a rigid collider, linearised as a plane for one step.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
struct PlaneContact {
    particle: u32,
    point: [f32; 3],
    normal: [f32; 3],
    friction: f32,
}

/// Everything that changes while the cloth moves: the whole state a snapshot restores.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClothState {
    /// Particle positions (metres).
    pub positions: Vec<[f32; 3]>,
    /// Particle velocities (m/s).
    pub velocities: Vec<[f32; 3]>,
    /// The particle held by the gripper, if any (it moves kinematically).
    pub pinned: Option<u32>,
    /// Simulated time in seconds.
    pub time: f64,
}

fn v3(p: [f32; 3]) -> Vec3A {
    Vec3A::new(p[0], p[1], p[2])
}

impl Solver {
    /// Builds the solver of a cloth mesh.
    pub fn new(mesh: &ClothMesh, cloth: &ClothConfig, sim: &SimConfig) -> Self {
        let springs = mesh
            .springs
            .iter()
            .map(|s| {
                let k = if s.kind == SpringKind::Bending { cloth.bending } else { cloth.elastic };
                SolverSpring {
                    a: s.a,
                    b: s.b,
                    rest: s.rest,
                    compliance: 1.0 / k,
                    structural: s.kind == SpringKind::Structural,
                }
            })
            .collect();
        let spacing = mesh.spacing[0].min(mesh.spacing[1]);
        Self {
            springs,
            particles: mesh.len(),
            rest: mesh.rest.clone(),
            particle_mass: cloth.mass / mesh.len() as f32,
            radius: 0.5 * cloth.thickness * spacing,
            damping: cloth.damping,
            friction: cloth.friction,
            self_collision: cloth.self_collision,
            exclusion: 2.5 * spacing.max(mesh.spacing[0].max(mesh.spacing[1])),
            dt: sim.dt,
            substeps: sim.substeps,
            gravity: sim.gravity,
            air_damping: sim.air_damping,
            rigid: RigidWorld::table(cloth.table_friction),
        }
    }

    /// Contact radius of a particle (half the layer thickness), in metres.
    pub fn radius(&self) -> f32 {
        self.radius
    }

    /// Largest length / rest length over the structural springs.
    pub fn max_stretch(&self, state: &ClothState) -> f32 {
        self.springs
            .iter()
            .filter(|s| s.structural)
            .map(|s| {
                let d = v3(state.positions[s.a as usize]) - v3(state.positions[s.b as usize]);
                d.length() / s.rest
            })
            .fold(0.0, f32::max)
    }

    /// Advances one step of `dt`; a pinned particle moves in a straight line from where it is to
    /// `pin_target` during the step.
    pub fn step(&self, state: &mut ClothState, pin_target: Option<[f32; 3]>, work: &mut Workspace) {
        let n = state.positions.len();
        work.load(state);
        let h = self.dt / self.substeps as f32;
        let pin = state.pinned.map(|p| p as usize);
        for i in 0..n {
            work.inv_mass[i] = if Some(i) == pin { 0.0 } else { 1.0 / self.particle_mass };
        }
        let pin_motion = pin.map(|p| {
            let start = work.x[p];
            let end = pin_target.map(v3).unwrap_or(start);
            (p, start, end)
        });
        self.prepare_springs(work, h);
        let fastest = measure_travel(work, self.dt);
        self.gather_plane_contacts(work, fastest);
        if self.self_collision {
            self.gather_self_pairs(work, fastest);
        } else {
            work.self_pairs.clear();
        }
        let gravity = Vec3A::new(0.0, 0.0, self.gravity) * h;
        let air = (1.0 - self.air_damping * h).max(0.0);
        for k in 1..=self.substeps {
            // Predict.
            for i in 0..n {
                work.prev[i] = work.x[i];
                if work.inv_mass[i] > 0.0 {
                    work.v[i] = (work.v[i] + gravity) * air;
                    work.x[i] += work.v[i] * h;
                }
            }
            if let Some((p, start, end)) = pin_motion {
                work.x[p] = start.lerp(end, k as f32 / self.substeps as f32);
            }
            self.solve_springs(work, k % 2 == 0);
            self.solve_plane_contacts(work);
            self.solve_self_contacts(work);
            let inv_h = 1.0 / h;
            for i in 0..n {
                work.v[i] = (work.x[i] - work.prev[i]) * inv_h;
            }
        }
        work.store(state);
        state.time += self.dt as f64;
    }

    /// The per-step constants of the spring pass: the correction scale of each end,
    /// w / ((1 + γ)(w_a + w_b) + α/h²), and γ.
    fn prepare_springs(&self, work: &mut Workspace, h: f32) {
        let inv_h2 = 1.0 / (h * h);
        work.spring_coef.clear();
        work.spring_coef.extend(self.springs.iter().map(|s| {
            let (wa, wb) = (work.inv_mass[s.a as usize], work.inv_mass[s.b as usize]);
            let gamma = s.compliance * self.damping / h;
            let inv_denom = 1.0 / ((1.0 + gamma) * (wa + wb) + s.compliance * inv_h2);
            SpringCoef { scale_a: wa * inv_denom, scale_b: wb * inv_denom, gamma }
        }));
    }

    /// Sweeps alternate direction between substeps, so a pull at either end of the lattice
    /// travels through it within one substep instead of one spring per substep.
    fn solve_springs(&self, work: &mut Workspace, reverse: bool) {
        let (x, prev) = (&mut work.x[..], &work.prev[..]);
        // One check for the whole pass instead of one per spring.
        assert!(prev.len() == x.len() && self.particles <= x.len() && work.spring_coef.len() == self.springs.len());
        let mut project = |s: &SolverSpring, c: &SpringCoef| {
            let (a, b) = (s.a as usize, s.b as usize);
            // SAFETY: every spring index is below `self.particles` (built from the mesh), checked
            // against the buffers' length above.
            let (xa, xb, pa, pb) =
                unsafe { (*x.get_unchecked(a), *x.get_unchecked(b), *prev.get_unchecked(a), *prev.get_unchecked(b)) };
            let d = xa - xb;
            let len = d.length();
            if len < 1e-9 {
                return;
            }
            let n = d / len;
            let rel = (xa - pa - (xb - pb)).dot(n);
            let corr = n * -((len - s.rest) + c.gamma * rel);
            unsafe {
                *x.get_unchecked_mut(a) = xa + corr * c.scale_a;
                *x.get_unchecked_mut(b) = xb - corr * c.scale_b;
            }
        };
        let pairs = self.springs.iter().zip(&work.spring_coef);
        if reverse {
            pairs.rev().for_each(|(s, c)| project(s, c));
        } else {
            pairs.for_each(|(s, c)| project(s, c));
        }
    }

    fn gather_plane_contacts(&self, work: &mut Workspace, fastest: f32) {
        work.planes.clear();
        let margin = self.radius + self.contact_margin(fastest);
        for (_, collider) in self.rigid.colliders.iter() {
            let aabb = collider.compute_aabb();
            let pose: &Pose = collider.position();
            for (i, x) in work.x.iter().enumerate() {
                if x.x < aabb.mins.x - margin
                    || x.y < aabb.mins.y - margin
                    || x.z < aabb.mins.z - margin
                    || x.x > aabb.maxs.x + margin
                    || x.y > aabb.maxs.y + margin
                    || x.z > aabb.maxs.z + margin
                {
                    continue;
                }
                let proj = collider.shape().project_point(pose, Vector::from(*x), false);
                let offset = Vector::from(*x) - proj.point;
                let dist = offset.length();
                if dist > margin && !proj.is_inside {
                    continue;
                }
                let normal = if dist < 1e-9 {
                    Vector::Z
                } else if proj.is_inside {
                    -offset / dist
                } else {
                    offset / dist
                };
                work.planes.push(PlaneContact {
                    particle: i as u32,
                    point: proj.point.into(),
                    normal: normal.into(),
                    friction: collider.friction(),
                });
            }
        }
    }

    /// How far a particle may travel in one step (plus slack), so contacts gathered at the start
    /// of a step stay valid through it; `fastest` is the largest travel at the current speeds.
    fn contact_margin(&self, fastest: f32) -> f32 {
        let gravity_drift = 0.5 * self.gravity.abs() * self.dt * self.dt;
        2.0 * (fastest + gravity_drift) + 0.5 * self.radius
    }

    fn solve_plane_contacts(&self, work: &mut Workspace) {
        for c in &work.planes {
            let i = c.particle as usize;
            if work.inv_mass[i] == 0.0 {
                continue;
            }
            let (p, nrm) = (v3(c.point), v3(c.normal));
            let pen = self.radius - (work.x[i] - p).dot(nrm);
            if pen <= 0.0 {
                continue;
            }
            work.x[i] += nrm * pen;
            // Coulomb friction on this substep's tangential displacement.
            let dx = work.x[i] - work.prev[i];
            let tangential = dx - nrm * dx.dot(nrm);
            let t = tangential.length();
            if t > 0.0 {
                let limit = c.friction * pen;
                work.x[i] -= tangential * if t <= limit { 1.0 } else { limit / t };
            }
        }
    }

    /// Candidate pairs for this step: within one diameter plus how far the two particles can
    /// close in on each other during the step (their speeds, gravity's drift, a slack). The grid
    /// is sized for the fastest pair; each pair is then held to its own bound, so the slow
    /// bottom layer does not pay for the swinging upper half.
    fn gather_self_pairs(&self, work: &mut Workspace, fastest: f32) {
        let dt = self.dt;
        let slack = self.gravity.abs() * dt * dt + 0.5 * self.radius;
        let diameter = 2.0 * self.radius;
        let reach = diameter + 2.0 * fastest + slack;
        let exclusion2 = self.exclusion * self.exclusion;
        let rest = &self.rest;
        work.grid.build(&work.x, reach);
        work.self_pairs.clear();
        let Workspace { grid, x, self_pairs, speed, .. } = work;
        grid.for_each_pair(|a, b| {
            let bound = diameter + speed[a] + speed[b] + slack;
            if (x[a] - x[b]).length_squared() < bound * bound {
                let (p, q) = (rest[a], rest[b]);
                if (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) >= exclusion2 {
                    self_pairs.push([a as u32, b as u32]);
                }
            }
        });
    }

    fn solve_self_contacts(&self, work: &mut Workspace) {
        let diameter = 2.0 * self.radius;
        let (x, prev, w) = (&mut work.x, &work.prev, &work.inv_mass);
        for pair in &work.self_pairs {
            let (a, b) = (pair[0] as usize, pair[1] as usize);
            let wsum = w[a] + w[b];
            if wsum <= 0.0 {
                continue;
            }
            let d = x[a] - x[b];
            let len = d.length();
            if len >= diameter || len < 1e-9 {
                continue;
            }
            let nrm = d / len;
            let pen = diameter - len;
            x[a] += nrm * (pen * w[a] / wsum);
            x[b] -= nrm * (pen * w[b] / wsum);
            // Friction on the relative tangential displacement of this substep.
            let rel = (x[a] - prev[a]) - (x[b] - prev[b]);
            let tangential = rel - nrm * rel.dot(nrm);
            let t = tangential.length();
            if t > 0.0 {
                let limit = self.friction * pen;
                let fix = tangential * (if t <= limit { 1.0 } else { limit / t } / wsum);
                x[a] -= fix * w[a];
                x[b] += fix * w[b];
            }
        }
    }
}

/// Fills `work.speed` with each particle's travel in one step at its current speed (|v| dt)
/// and returns the largest: both contact gathers size their margins from it.
fn measure_travel(work: &mut Workspace, dt: f32) -> f32 {
    work.speed.clear();
    work.speed.extend(work.v.iter().map(|v| v.length() * dt));
    work.speed.iter().copied().fold(0.0, f32::max)
}

/// Scratch buffers of a step, reused between steps so stepping allocates nothing.
#[derive(Default, Clone)]
pub struct Workspace {
    x: Vec<Vec3A>,
    v: Vec<Vec3A>,
    prev: Vec<Vec3A>,
    inv_mass: Vec<f32>,
    spring_coef: Vec<SpringCoef>,
    planes: Vec<PlaneContact>,
    self_pairs: Vec<[u32; 2]>,
    /// Per-particle travel bound of the current step (speed x dt).
    speed: Vec<f32>,
    grid: Grid,
}

impl Workspace {
    fn load(&mut self, state: &ClothState) {
        let n = state.positions.len();
        self.x.clear();
        self.x.extend(state.positions.iter().map(|p| v3(*p)));
        self.v.clear();
        self.v.extend(state.velocities.iter().map(|p| v3(*p)));
        self.prev.resize(n, Vec3A::ZERO);
        self.inv_mass.resize(n, 0.0);
    }

    fn store(&self, state: &mut ClothState) {
        for (p, x) in state.positions.iter_mut().zip(&self.x) {
            *p = (*x).into();
        }
        for (p, v) in state.velocities.iter_mut().zip(&self.v) {
            *p = (*v).into();
        }
    }
}

/// A uniform grid over the particles' bounding box (counting sort, no hashing), for the
/// self-contact candidates.
#[derive(Default, Clone)]
struct Grid {
    origin: Vec3A,
    cell: f32,
    dims: [usize; 3],
    starts: Vec<u32>,
    order: Vec<u32>,
    keys: Vec<u32>,
}

impl Grid {
    fn coords(&self, p: Vec3A) -> [usize; 3] {
        let q = (p - self.origin) / self.cell;
        [
            (q.x as usize).min(self.dims[0] - 1),
            (q.y as usize).min(self.dims[1] - 1),
            (q.z as usize).min(self.dims[2] - 1),
        ]
    }

    fn key(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    fn build(&mut self, x: &[Vec3A], cell: f32) {
        let (mut lo, mut hi) = (Vec3A::splat(f32::INFINITY), Vec3A::splat(f32::NEG_INFINITY));
        for p in x {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        self.origin = lo;
        // Cap the grid's size: a cloth flung far apart still gets a bounded grid.
        let extent = (hi - lo).max_element();
        self.cell = cell.max(extent / 256.0);
        let d = ((hi - lo) / self.cell).floor();
        self.dims = [d.x as usize + 1, d.y as usize + 1, d.z as usize + 1];
        let cells = self.dims.iter().product::<usize>();
        self.starts.clear();
        self.starts.resize(cells + 1, 0);
        self.keys.clear();
        for p in x {
            let k = self.key(self.coords(*p)) as u32;
            self.keys.push(k);
            self.starts[k as usize + 1] += 1;
        }
        for c in 0..cells {
            self.starts[c + 1] += self.starts[c];
        }
        self.order.clear();
        self.order.resize(x.len(), 0);
        let mut fill = self.starts.clone();
        for (i, k) in self.keys.iter().enumerate() {
            let slot = &mut fill[*k as usize];
            self.order[*slot as usize] = i as u32;
            *slot += 1;
        }
    }

    /// Calls `f(a, b)` once for every unordered pair of particles in the same or neighbouring
    /// cells: each particle looks at the particles after it in its own cell and in the 13
    /// "forward" neighbour cells, so no pair is visited twice.
    fn for_each_pair(&self, mut f: impl FnMut(usize, usize)) {
        let [nx, ny, nz] = self.dims;
        for (slot, &a) in self.order.iter().enumerate() {
            let a = a as usize;
            let key = self.keys[a] as usize;
            let (cx, cy, cz) = (key % nx, (key / nx) % ny, key / (nx * ny));
            let (x0, x1) = (cx.saturating_sub(1), (cx + 1).min(nx - 1));
            let mut visit = |range: std::ops::Range<usize>| {
                for &b in &self.order[range] {
                    f(a, b as usize);
                }
            };
            // Own row: the rest of its cell and the next cell along x (contiguous in the order).
            visit(slot + 1..self.starts[self.key([x1, cy, cz]) + 1] as usize);
            // The next row along y in this layer, and the three rows of the next layer.
            if cy + 1 < ny {
                visit(
                    self.starts[self.key([x0, cy + 1, cz])] as usize
                        ..self.starts[self.key([x1, cy + 1, cz]) + 1] as usize,
                );
            }
            if cz + 1 < nz {
                for y in cy.saturating_sub(1)..=(cy + 1).min(ny - 1) {
                    visit(
                        self.starts[self.key([x0, y, cz + 1])] as usize
                            ..self.starts[self.key([x1, y, cz + 1]) + 1] as usize,
                    );
                }
            }
        }
    }
}
