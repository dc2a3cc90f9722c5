//! The alternative measured for `docs/DESIGN.md`: the same Triangular half-fold on rapier's own
//! `SoftBody` cloth (particles, structural/shear/bending edges, self-contacts), for speed and
//! stretch next to HalfFold's solver.
//!
//! `cargo run --release -p halffold-env --example rapier_softbody -- [resolution] [edge_hz] [self_contacts 0|1] [substeps]`
use std::time::Instant;

use rapier3d::prelude::*;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let n: usize = args.first().map(|s| s.parse().unwrap()).unwrap_or(25);
    let hz: f32 = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(30.0);
    let self_contacts = args.get(2).map(|s| s == "1").unwrap_or(true);
    let substeps: usize = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(4);

    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, 0.0, -9.81);
    world.integration_parameters.dt = 0.01;
    world.integration_parameters.num_solver_iterations = substeps;
    world.integration_parameters.length_unit = 0.1;
    let spacing = 0.2 / (n - 1) as f32;
    let radius = 0.45 * spacing;
    let table = world.insert_body(RigidBodyBuilder::fixed());
    world.insert_collider(
        ColliderBuilder::cuboid(1.0, 1.0, 0.05).translation(Vector::new(0.0, 0.0, -0.05)).friction(1.0),
        Some(table),
    );
    // Particle (i, j) at origin + i du + j dv: the corner (-0.1, +0.1) is i = 0, j = n - 1.
    let cloth = SoftBodyBuilder::cloth(
        Vector::new(-0.1, -0.1, radius),
        Vector::new(spacing, 0.0, 0.0),
        Vector::new(0.0, spacing, 0.0),
        n,
        n,
    )
    .mass(0.1)
    .particle_radius(radius)
    .self_contacts(self_contacts)
    .softness(SpringCoefficients::new(hz, 1.0))
    .pinned_particles([(n - 1) as u32]);
    let handle = world.insert_soft_body(cloth);
    let grasp = n - 1;
    let start = world.soft_bodies[handle].particle_position(grasp);
    let lifted = start + Vector::new(0.0, 0.0, 0.01);
    let apex = Vector::new(-0.1, 0.0, 0.08);
    let place = Vector::new(-0.1, -0.1, 0.01);
    let mut waypoints = vec![lifted];
    for (a, b) in [(lifted, apex), (apex, place)] {
        let k = ((b - a).length() / 0.03).ceil() as usize;
        waypoints.extend((1..=k).map(|i| a + (b - a) * (i as f32 / k as f32)));
    }
    let t0 = Instant::now();
    let (mut at, mut steps, mut stretch) = (start, 0usize, 0.0f32);
    for target in &waypoints {
        for s in 1..=8 {
            world.soft_bodies[handle].set_particle_kinematic_target(grasp, at + (*target - at) * (s as f32 / 8.0));
            world.step();
            steps += 1;
        }
        at = *target;
        let body = &world.soft_bodies[handle];
        for e in body.edges().iter().filter(|e| e.kind == SoftBodyEdgeKind::Structural) {
            let len = (body.particle_position(e.vertices[0] as usize) - body.particle_position(e.vertices[1] as usize))
                .length();
            stretch = stretch.max(len / e.rest_length);
        }
    }
    world.soft_bodies[handle].set_particle_pinned(grasp, false);
    for _ in 0..28 {
        world.step();
        steps += 1;
    }
    let elapsed = t0.elapsed().as_secs_f64();
    println!(
        "rapier SoftBody {n}x{n}, edges {hz} Hz, self-contacts {self_contacts}, {substeps} substeps: {steps} steps of 0.01 s, {:.2} ms/step, episode {:.0} ms, max stretch {stretch:.2}",
        elapsed * 1e3 / steps as f64,
        elapsed * 1e3
    );
}
