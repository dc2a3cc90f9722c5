//! Camera observations over a real HalfFold: the cloud sees what the cameras see, the t = 0
//! segmentation reproduces the geometric split, shapes are fixed, noise is seeded, and bad
//! settings name their field.

mod common;

use halffold_env::prelude::*;
use halffold_env::{
    pants_outline, Camera, CameraIntrinsics, LabelNoise, ObsMode, PaddedCloud, Perceiver, PerceptionConfig, PoseConfig,
    NOISY_TRACKER,
};

fn env_with(rotation: f32) -> HalfFold {
    let mut env = HalfFold::new(EnvConfig::default()).unwrap();
    let pose = PoseConfig { rotation, translation: [0.0, 0.0] };
    env.reset(Some(3), &ResetOptions { pose: Some(pose), ..Default::default() }).unwrap();
    env
}

fn top_camera() -> Camera {
    Camera::new(CameraIntrinsics::from_fov_y(320, 240, 60.0).unwrap(), [0.0, 0.0, 0.5], [0.0; 3], [0.0, 1.0, 0.0])
        .unwrap()
}

/// Runs the Triangular fold to the end, observing after every action; returns the actions.
fn fold(env: &mut HalfFold, mut observe: impl FnMut(&HalfFold)) -> Vec<[f32; 3]> {
    let mut done_actions = Vec::new();
    let actions = common::triangular_actions(env.gripper(), env.place(), 0.08, env.config().task.action_norm);
    for a in actions {
        let done = env.step(a).unwrap().terminated;
        done_actions.push(a);
        observe(env);
        if done {
            break;
        }
    }
    while !env.is_done() {
        let (g, p) = (env.gripper(), env.place());
        let a = [p[0] - g[0], p[1] - g[1], p[2] - g[2]];
        env.step(a).unwrap();
        done_actions.push(a);
        observe(env);
    }
    done_actions
}

fn valid(cloud: &PaddedCloud) -> Vec<([f32; 3], i8)> {
    cloud.points.iter().zip(&cloud.labels).zip(&cloud.valid).filter(|(_, v)| **v).map(|((p, l), _)| (*p, *l)).collect()
}

#[test]
fn flat_cloth_from_above_backprojects_onto_its_area_within_one_voxel() {
    let env = env_with(0.0);
    for cameras in [vec![top_camera()], Camera::default_pair().to_vec()] {
        let cfg = PerceptionConfig { cameras, ..Default::default() };
        let voxel = cfg.voxel_size;
        let mut p = Perceiver::new(&env, cfg, 0).unwrap();
        let obs = p.observe(&env, ObsMode::CameraNoLabel).unwrap();
        let pts = valid(&obs.cloud);
        assert_eq!(obs.dropped, 0);
        // Every point lies on the cloth grown by one voxel, close to the cloth's height.
        for (q, l) in &pts {
            assert_eq!(*l, -1);
            assert!(q[0].abs() <= 0.1 + voxel && q[1].abs() <= 0.1 + voxel, "{q:?}");
            assert!(q[2] > -voxel && q[2] < 0.02, "{q:?}");
        }
        // Every particle has a point within one voxel: the cloth's whole area is seen (but
        // for the grasped corner, under the gripper).
        let g = env.gripper();
        let hidden = p.config().render.gripper_radius + voxel;
        for x in env.positions().iter().filter(|x| (x[0] - g[0]).hypot(x[1] - g[1]) > hidden) {
            let d = pts.iter().map(|(q, _)| (q[0] - x[0]).hypot(q[1] - x[1])).fold(f32::INFINITY, f32::min);
            assert!(d <= voxel, "particle {x:?}: nearest point {d}");
        }
        // The occupied voxels cover the cloth's area, up to one voxel around the outline.
        let area = pts.len() as f32 * voxel * voxel;
        let (lo, hi) = ((0.2 - 2.0 * voxel).powi(2), (0.2 + 2.0 * voxel).powi(2));
        assert!(area > lo && area < hi, "{area} not in ({lo}, {hi})");
    }
}

#[test]
fn folded_cloth_cloud_misses_the_covered_bottom_layer() {
    let mut env = env_with(0.0);
    let dense =
        |cameras: Vec<Camera>| PerceptionConfig { cameras, voxel_size: 0.0, max_points: 65536, ..Default::default() };
    let mut top = Perceiver::new(&env, dense(vec![top_camera()]), 0).unwrap();
    let mut pair = Perceiver::new(&env, dense(Camera::default_pair().to_vec()), 0).unwrap();
    let mut voxel = Perceiver::new(&env, PerceptionConfig::default(), 0).unwrap();
    let bottom_points = |c: &PaddedCloud| valid(c).iter().filter(|(_, l)| *l == 0).count();
    let flat_bottom = bottom_points(&voxel.observe(&env, ObsMode::Camera).unwrap().cloud);
    fold(&mut env, |_| {});
    let pos = env.positions();
    let labels = env.labels();
    let spacing = env.mesh().spacing[0];
    // Bottom particles under the folded layer: upper particles lie above them all around,
    // within two lattice spacings (a full disc holds 13 lattice points).
    let covered: Vec<usize> = (0..pos.len())
        .filter(|&b| {
            labels[b] == 0
                && (0..pos.len())
                    .filter(|&u| {
                        labels[u] == 1
                            && (pos[u][0] - pos[b][0]).hypot(pos[u][1] - pos[b][1]) < 2.0 * spacing
                            && pos[u][2] > pos[b][2] + 0.002
                    })
                    .count()
                    >= 12
        })
        .collect();
    // Its interior: covered particles whose lattice neighbours (rest layout) are all covered.
    let rest = &env.mesh().rest;
    let interior: Vec<usize> = covered
        .iter()
        .copied()
        .filter(|&b| {
            (0..pos.len()).all(|n| {
                (rest[n][0] - rest[b][0]).hypot(rest[n][1] - rest[b][1]) > 1.5 * spacing || covered.contains(&n)
            })
        })
        .collect();
    assert!(interior.len() > 20, "the fold covers only {} bottom particles", interior.len());
    let upper = labels.iter().filter(|&&l| l == 1).count();
    for (name, p, max_interior_seen) in [("top", &mut top, 0.05), ("default pair", &mut pair, 0.5)] {
        let mut is_seen = vec![false; pos.len()];
        for q in p.capture_points(&env, true).unwrap() {
            is_seen[q.particle as usize] = true;
        }
        let interior_seen = interior.iter().filter(|&&b| is_seen[b]).count();
        let covered_seen = covered.iter().filter(|&&b| is_seen[b]).count();
        let upper_seen = (0..pos.len()).filter(|&i| labels[i] == 1 && is_seen[i]).count();
        println!(
            "{name}: covered {} (seen {covered_seen}), interior {} (seen {interior_seen}); upper seen {upper_seen} of {upper}",
            covered.len(),
            interior.len()
        );
        // From above the covered layer is hidden; the 41° cameras see some way under the
        // crumpled folded layer (it lies 1–3 cm above the bottom one), but not its middle.
        assert!(
            interior_seen as f32 <= max_interior_seen * interior.len() as f32,
            "{name}: {interior_seen} of {} covered particles seen",
            interior.len()
        );
        assert!(upper_seen * 10 >= upper * 7, "{name}: {upper_seen} of {upper}");
    }
    // The default cloud holds fewer bottom points than the flat cloth's: the fold hides them.
    let folded_bottom = bottom_points(&voxel.observe(&env, ObsMode::Camera).unwrap().cloud);
    let cloud = voxel.last_cloud().clone();
    let near_bottom_voxel = interior
        .iter()
        .filter(|&&b| {
            valid(&cloud).iter().any(|(q, l)| {
                *l == 0
                    && ((q[0] - pos[b][0]).powi(2) + (q[1] - pos[b][1]).powi(2) + (q[2] - pos[b][2]).powi(2)).sqrt()
                        < 0.004
            })
        })
        .count();
    println!(
        "bottom voxels: flat {flat_bottom}, folded {folded_bottom}; {near_bottom_voxel} of {} covered have one",
        interior.len()
    );
    assert!(folded_bottom * 10 < flat_bottom * 9, "{folded_bottom} vs flat {flat_bottom}");
    assert!(near_bottom_voxel * 4 <= interior.len(), "{near_bottom_voxel} of {}", interior.len());
}

#[test]
fn labels_at_t0_match_the_geometric_split() {
    for rotation in [0.0, 20.0, -30.0, 45.0, -45.0] {
        let env = env_with(rotation);
        let p = Perceiver::new(&env, PerceptionConfig::default(), 0).unwrap();
        let mismatch = p.particle_labels().iter().zip(env.labels()).filter(|(a, b)| a != b).count();
        assert_eq!(mismatch, 0, "rotation {rotation}: {mismatch} particles labelled differently");
        // The t = 0 cloud: upper points on the pick side, bottom points on the place side.
        let line = p.segmentation().fold_line;
        let voxel = p.config().voxel_size;
        for (q, l) in valid(p.last_cloud()) {
            let d = line.signed_distance([q[0], q[1]]);
            match l {
                1 => assert!(d > -voxel, "upper point {q:?} at {d}"),
                0 => assert!(d < voxel, "bottom point {q:?} at {d}"),
                other => panic!("unlabelled t = 0 point {other}"),
            }
        }
        // The fold segment crosses the cloth along the fold line.
        let [a, b] = p.segmentation().fold_segment.expect("fold line crosses the polygon");
        assert!(line.signed_distance(a).abs() < 1e-4 && line.signed_distance(b).abs() < 1e-4);
        assert!((a[0] - b[0]).hypot(a[1] - b[1]) > 0.18, "{a:?} {b:?}");
    }
}

fn max_vertex_error(fitted: &[[f32; 2]], truth: &[[f32; 2]]) -> f32 {
    truth
        .iter()
        .map(|t| fitted.iter().map(|f| (f[0] - t[0]).hypot(f[1] - t[1])).fold(f32::INFINITY, f32::min))
        .fold(0.0, f32::max)
}

#[test]
fn polygon_fit_finds_rotated_rectangle_corners_and_pants_vertices() {
    for rotation in [-45.0f32, -30.0, 0.0, 15.0, 45.0] {
        let env = env_with(rotation);
        let p = Perceiver::new(&env, PerceptionConfig::default(), 0).unwrap();
        let (s, c) = rotation.to_radians().sin_cos();
        let corners: Vec<[f32; 2]> = [[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]]
            .iter()
            .map(|r: &[f32; 2]| [c * r[0] - s * r[1], s * r[0] + c * r[1]])
            .collect();
        let poly = &p.segmentation().polygon;
        assert_eq!(poly.len(), 4);
        let e = max_vertex_error(poly, &corners);
        assert!(e < 0.01, "rotation {rotation}: corner error {e} ({poly:?})");
    }
    // Pants: 7 vertices inferred from the cloth's outline.
    let mut config = EnvConfig::default();
    config.cloth.polygon = Some(pants_outline());
    let mut env = HalfFold::new(config).unwrap();
    env.reset(Some(0), &ResetOptions::default()).unwrap();
    let p = Perceiver::new(&env, PerceptionConfig::default(), 0).unwrap();
    let poly = &p.segmentation().polygon;
    assert_eq!(poly.len(), 7);
    // The lattice clipped to the outline lies within one spacing of it.
    let spacing = env.mesh().spacing[0];
    let e = max_vertex_error(poly, &pants_outline());
    assert!(e < 1.5 * spacing, "pants vertex error {e} ({poly:?})");
    let mismatch = p.particle_labels().iter().zip(env.labels()).filter(|(a, b)| a != b).count();
    assert_eq!(mismatch, 0);
}

#[test]
fn every_mode_has_fixed_shapes_with_a_validity_mask() {
    let mut env = env_with(0.0);
    let mut p = Perceiver::new(&env, PerceptionConfig::default(), 0).unwrap();
    let mut small = Perceiver::new(&env, PerceptionConfig { max_points: 64, ..Default::default() }, 0).unwrap();
    let mut checked = 0;
    fold(&mut env, |env| {
        for mode in ObsMode::ALL {
            let obs = p.observe(env, mode).unwrap();
            let c = &obs.cloud;
            assert_eq!((c.points.len(), c.labels.len(), c.valid.len()), (1024, 1024, 1024));
            assert_eq!(c.len_valid() + obs.dropped, obs.points);
            assert_eq!(obs.dropped, c.dropped);
            for i in 0..1024 {
                if !c.valid[i] {
                    assert_eq!((c.points[i], c.labels[i]), ([0.0; 3], -1));
                } else if mode == ObsMode::CameraNoLabel {
                    assert_eq!(c.labels[i], -1);
                } else {
                    assert!(c.labels[i] == 0 || c.labels[i] == 1);
                }
            }
            match (mode, &obs.images) {
                (ObsMode::Rgbd, Some(images)) => {
                    assert_eq!(images.len(), 2);
                    for im in images {
                        assert_eq!((im.width, im.height), (320, 240));
                        assert_eq!((im.depth.len(), im.rgb.len()), (320 * 240, 320 * 240 * 3));
                        assert!(im.depth.iter().all(|d| d.is_finite() && *d >= 0.0));
                    }
                }
                (ObsMode::Rgbd, None) => panic!("rgbd without images"),
                (_, images) => assert!(images.is_none()),
            }
        }
        let obs = small.observe(env, ObsMode::Camera).unwrap();
        assert_eq!(obs.cloud.points.len(), 64);
        assert_eq!(obs.cloud.len_valid(), 64);
        assert_eq!(obs.dropped, obs.points - 64);
        assert!(obs.dropped > 0);
        checked += 1;
    });
    assert!(checked >= 5);
}

#[test]
fn same_seed_same_noisy_cloud_and_state_round_trips() {
    let mut env = env_with(0.0);
    let cfg = PerceptionConfig { depth_noise_std: 0.002, label_noise: Some(NOISY_TRACKER), ..Default::default() };
    let mut a = Perceiver::new(&env, cfg.clone(), 11).unwrap();
    let mut b = Perceiver::new(&env, cfg.clone(), 11).unwrap();
    let mut c = Perceiver::new(&env, cfg.clone(), 12).unwrap();
    assert_eq!(a, b);
    assert_ne!(a.last_cloud(), c.last_cloud());
    let mut saved = None;
    let mut step = 0;
    let mut replay = Vec::new();
    let actions = fold(&mut env, |env| {
        let oa = a.observe(env, ObsMode::Camera).unwrap();
        let ob = b.observe(env, ObsMode::Camera).unwrap();
        let oc = c.observe(env, ObsMode::Camera).unwrap();
        assert_eq!(oa, ob);
        assert_ne!(oa.cloud, oc.cloud);
        assert_eq!(a.estimated_iou(), b.estimated_iou());
        if step == 2 {
            saved = Some((a.to_bytes(), serde_json::to_string(&a).unwrap(), a.clone(), env.snapshot()));
        }
        if step > 2 {
            replay.push(oa);
        }
        step += 1;
    });
    // A restored (bincode, JSON, clone) perceiver continues bit-identically on the restored env.
    let (bytes, json, cloned, snapshot) = saved.unwrap();
    for mut restored in [Perceiver::from_bytes(&bytes).unwrap(), serde_json::from_str(&json).unwrap(), cloned] {
        env.restore(&snapshot).unwrap();
        assert_eq!(actions.len(), replay.len() + 3);
        for (k, a) in actions[3..].iter().enumerate() {
            env.step(*a).unwrap();
            assert_eq!(restored.observe(&env, ObsMode::Camera).unwrap(), replay[k], "step {k}");
        }
        assert!(env.is_done());
    }
    assert!(Perceiver::from_bytes(&[1, 2, 3]).is_err());
}

fn field_of(e: Error) -> String {
    match e {
        Error::InvalidConfig { field, .. } => field,
        other => panic!("expected InvalidConfig, got {other:?}"),
    }
}

#[test]
fn bad_perception_config_errors_name_the_field() {
    let env = env_with(0.0);
    let good = PerceptionConfig::default();
    assert!(good.validate().is_ok());
    let cases: Vec<(PerceptionConfig, &str)> = vec![
        (PerceptionConfig { cameras: vec![], ..good.clone() }, "perception.cameras"),
        (PerceptionConfig { voxel_size: -0.001, ..good.clone() }, "perception.voxel_size"),
        (PerceptionConfig { voxel_size: f32::NAN, ..good.clone() }, "perception.voxel_size"),
        (PerceptionConfig { depth_noise_std: 1.0, ..good.clone() }, "perception.depth_noise_std"),
        (PerceptionConfig { max_points: 0, ..good.clone() }, "perception.max_points"),
        (PerceptionConfig { outlier_radius: 0.0, ..good.clone() }, "perception.outlier_radius"),
        (PerceptionConfig { polygon_vertices: Some(2), ..good.clone() }, "perception.polygon_vertices"),
        (PerceptionConfig { iou_cell: 0.0, ..good.clone() }, "perception.iou_cell"),
        (
            PerceptionConfig {
                label_noise: Some(LabelNoise { boundary_distance: 0.02, flip_probability: 1.5 }),
                ..good.clone()
            },
            "perception.label_noise.flip_probability",
        ),
        (
            PerceptionConfig {
                label_noise: Some(LabelNoise { boundary_distance: -1.0, flip_probability: 0.5 }),
                ..good.clone()
            },
            "perception.label_noise.boundary_distance",
        ),
    ];
    for (cfg, field) in cases {
        assert_eq!(field_of(cfg.validate().unwrap_err()), field);
        // Construction reports the same error.
        assert_eq!(field_of(Perceiver::new(&env, cfg, 0).unwrap_err()), field);
    }
    // Bad camera parameters name the camera and the parameter.
    let mut cfg = good.clone();
    cfg.cameras[1].intrinsics.width = 0;
    let err = cfg.validate().unwrap_err();
    assert!(err.to_string().contains("1..=4096"), "{err}");
    assert_eq!(field_of(err), "perception.cameras[1].intrinsics.width");
    let mut cfg = good.clone();
    cfg.cameras[0].intrinsics.fx = -3.0;
    assert_eq!(field_of(cfg.validate().unwrap_err()), "perception.cameras[0].intrinsics.fx");
    let mut cfg = good.clone();
    cfg.cameras[0].target = cfg.cameras[0].eye;
    assert_eq!(field_of(cfg.validate().unwrap_err()), "perception.cameras[0].target");
    let mut cfg = good.clone();
    cfg.cameras[1].up = [0.0; 3];
    assert_eq!(field_of(cfg.validate().unwrap_err()), "perception.cameras[1].up");
    // A valid camera that does not see the cloth: the t = 0 fit says so.
    let away = Camera::new(Camera::default_intrinsics(), [0.0, 0.0, 0.5], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]).unwrap();
    let err = Perceiver::new(&env, PerceptionConfig { cameras: vec![away], ..good.clone() }, 0).unwrap_err();
    assert!(err.to_string().contains("perception.points"), "{err}");
    // JSON: missing fields default, unknown fields are errors.
    let c = PerceptionConfig::from_json(r#"{"voxel_size": 0.005, "max_points": 512}"#).unwrap();
    assert_eq!((c.voxel_size, c.max_points, c.cameras.len()), (0.005, 512, 2));
    assert!(matches!(PerceptionConfig::from_json(r#"{"voxel": 0.005}"#), Err(Error::Parse { .. })));
    assert_eq!(field_of(PerceptionConfig::from_json(r#"{"max_points": 0}"#).unwrap_err()), "perception.max_points");
    assert_eq!(ObsMode::parse("camera_nolabel").unwrap(), ObsMode::CameraNoLabel);
    assert_eq!(field_of(ObsMode::parse("pointcloud").unwrap_err()), "obs_mode");
    assert_eq!(serde_json::to_string(&ObsMode::Rgbd).unwrap(), "\"rgbd\"");
}

#[test]
fn iou_estimates_follow_the_ground_truth() {
    let mut env = env_with(0.0);
    let mut p = Perceiver::new(&env, PerceptionConfig::default(), 0).unwrap();
    assert!((p.estimated_iou() - env.iou()).abs() < 0.05, "{} vs {}", p.estimated_iou(), env.iou());
    fold(&mut env, |_| {});
    let obs = p.observe(&env, ObsMode::Camera).unwrap();
    let (labelled, nolabel, truth) =
        (p.estimate_iou_labelled(&obs.cloud), p.estimate_iou_nolabel(&obs.cloud), env.iou());
    println!("final: truth {truth:.3}, labelled {labelled:.3}, no semantics {nolabel:.3}");
    assert_eq!(p.estimated_iou(), labelled);
    assert!((labelled - truth).abs() < 0.1, "labelled {labelled} vs {truth}");
    assert!(nolabel < 0.1 && truth > 0.2, "no semantics {nolabel} vs {truth}");
    // The unlabelled observation's estimate is the fold-line one.
    p.observe(&env, ObsMode::CameraNoLabel).unwrap();
    assert_eq!(p.estimated_iou(), nolabel);
}

#[test]
fn rgb_array_shows_the_views_and_the_labelled_cloud() {
    let mut env = env_with(0.0);
    env.step([0.0, -0.02, 0.03]).unwrap();
    let mut p = Perceiver::new(&env, PerceptionConfig::default(), 0).unwrap();
    p.observe(&env, ObsMode::Camera).unwrap();
    let img = p.render_rgb(&env).unwrap();
    assert_eq!((img.width, img.height), (2 * 320 + 240, 240));
    assert_eq!(img.data.len(), (img.width * img.height * 3) as usize);
    let count = |x0: u32, x1: u32, rgb: [u8; 3]| {
        (0..img.height)
            .flat_map(|r| (x0..x1).map(move |c| (r, c)))
            .filter(|&(r, c)| {
                let i = 3 * (r * img.width + c) as usize;
                img.data[i..i + 3] == rgb
            })
            .count()
    };
    // The cloud panel shows upper (orange) and bottom (blue) points.
    assert!(count(640, 880, [220, 90, 60]) > 500);
    assert!(count(640, 880, [60, 125, 210]) > 500);
    // The views show the cloth.
    assert!(p.cloth_pixels().iter().all(|&n| n > 3000), "{:?}", p.cloth_pixels());
}
