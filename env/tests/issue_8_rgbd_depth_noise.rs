//! Issue 8: `depth_noise_std` used to reach only the point cloud; in `rgbd` mode the depth
//! images came out clean. The images now carry the same noise model: the cloth pixels the very
//! draws the cloud was made from, the table and the gripper draws from a side stream of the
//! perceiver's generator, so the noisy images are seeded, and the clouds of every mode are what
//! they were.

use halffold_env::prelude::*;
use halffold_env::{CameraObservation, ObsMode, Perceiver, PerceptionConfig};

fn observe(noise: f32, seed: u64, mode: ObsMode) -> Vec<CameraObservation> {
    let mut env = HalfFold::new(EnvConfig::default()).unwrap();
    env.reset(Some(1), &ResetOptions::default()).unwrap();
    let config = PerceptionConfig { depth_noise_std: noise, ..Default::default() };
    let mut perceiver = Perceiver::new(&env, config, seed).unwrap();
    let mut out = vec![perceiver.observe(&env, mode).unwrap()];
    for a in [[0.0, -0.02, 0.02], [0.0, -0.02, 0.01]] {
        env.step(a).unwrap();
        out.push(perceiver.observe(&env, mode).unwrap());
    }
    out
}

fn depths(obs: &[CameraObservation]) -> Vec<Vec<u32>> {
    obs.iter().flat_map(|o| o.images.as_ref().unwrap()).map(|i| i.depth.iter().map(|d| d.to_bits()).collect()).collect()
}

#[test]
fn noisy_rgbd_depth_differs_from_clean_and_replays_with_its_seed() {
    let clean = observe(0.0, 5, ObsMode::Rgbd);
    let noisy = observe(0.003, 5, ObsMode::Rgbd);
    let (c, n) = (depths(&clean), depths(&noisy));
    assert_eq!(n, depths(&observe(0.003, 5, ObsMode::Rgbd)), "the same seed gives the same images");
    assert_ne!(n, depths(&observe(0.003, 6, ObsMode::Rgbd)), "another seed gives other images");
    for (clean, noisy) in c.iter().zip(&n) {
        let (clean, noisy): (Vec<f32>, Vec<f32>) =
            (clean.iter().map(|b| f32::from_bits(*b)).collect(), noisy.iter().map(|b| f32::from_bits(*b)).collect());
        let seen: Vec<(f32, f32)> =
            clean.iter().zip(&noisy).filter(|(c, _)| **c > 0.0).map(|(c, n)| (*c, *n)).collect();
        assert!(seen.len() > 1000, "{} pixels seen", seen.len());
        // Nearly every pixel moved, by about the noise's size; nothing appears where nothing is seen.
        let moved = seen.iter().filter(|(c, n)| c != n).count();
        assert!(moved * 100 >= seen.len() * 99, "{moved} of {} pixels noisy", seen.len());
        let rms = (seen.iter().map(|(c, n)| (n - c).powi(2)).sum::<f32>() / seen.len() as f32).sqrt();
        assert!((0.002..0.004).contains(&rms), "rms {rms}");
        assert!(clean.iter().zip(&noisy).all(|(c, n)| *c > 0.0 || *n == 0.0));
    }
}

#[test]
fn the_image_noise_leaves_the_clouds_as_they_were() {
    // The labelled cloud of rgbd mode is the camera mode's, step after step, noise or not.
    for noise in [0.0, 0.003] {
        let rgbd = observe(noise, 9, ObsMode::Rgbd);
        let camera = observe(noise, 9, ObsMode::Camera);
        for (a, b) in rgbd.iter().zip(&camera) {
            assert_eq!(a.cloud, b.cloud);
        }
    }
    // Without noise the images are the clean render.
    assert_eq!(depths(&observe(0.0, 1, ObsMode::Rgbd)), depths(&observe(0.0, 2, ObsMode::Rgbd)));
}
