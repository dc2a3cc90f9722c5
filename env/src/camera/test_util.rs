//! Test fixtures: the default 25x25 cloth, flat and folded.

use rand::Rng;

use super::cloud::CloudPoint;
use super::raster::ClothScene;
use super::{Camera, CameraError};
use crate::PerceptionConfig;

/// Cloth particle grid plus triangles and labels.
pub(crate) struct TestCloth {
    pub positions: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
    pub labels: Vec<u8>,
}

impl TestCloth {
    /// The cloud the Perceiver's capture pipeline ([`super::cloud::Pipeline`]) makes of this
    /// cloth with `config`'s settings on `cameras` (depth only: the cloud needs no colour),
    /// labelled by the cloth's labels when `labelled`.
    pub fn capture<R: Rng + ?Sized>(
        &self,
        cameras: &[Camera],
        labelled: bool,
        config: &PerceptionConfig,
        rng: &mut R,
    ) -> Result<Vec<CloudPoint>, CameraError> {
        let config = PerceptionConfig { cameras: cameras.to_vec(), ..config.clone() };
        config.validate().expect("test configs are valid");
        let labels = labelled.then_some(self.labels.as_slice());
        config.pipeline(false).capture(&self.scene(None), labels, rng, &mut Vec::new(), Vec::new())
    }

    pub fn scene(&self, gripper: Option<[f32; 3]>) -> ClothScene<'_> {
        ClothScene { positions: &self.positions, triangles: &self.triangles, labels: &self.labels, gripper }
    }
}

pub(crate) const N: usize = 25;
pub(crate) const SIZE: f32 = 0.2;
pub(crate) const FLAT_Z: f32 = 0.0037;

/// Flat 0.2 x 0.2 m cloth centred at the origin; y > 0 is the upper half (label 1).
pub(crate) fn flat_cloth() -> TestCloth {
    let h = SIZE / (N - 1) as f32;
    let mut positions = Vec::with_capacity(N * N);
    let mut labels = Vec::with_capacity(N * N);
    for j in 0..N {
        for i in 0..N {
            let x = (i as f32 - 12.0) * h;
            let y = (j as f32 - 12.0) * h;
            positions.push([x, y, FLAT_Z]);
            labels.push(u8::from(y > 0.0));
        }
    }
    let mut triangles = Vec::new();
    for j in 0..N - 1 {
        for i in 0..N - 1 {
            let a = (j * N + i) as u32;
            let b = a + 1;
            let c = a + N as u32;
            let d = c + 1;
            triangles.push([a, b, d]);
            triangles.push([a, d, c]);
        }
    }
    TestCloth { positions, triangles, labels }
}

/// Upper half mirrored onto the bottom at z + 0.0075 (a finished half fold).
pub(crate) fn folded_cloth() -> TestCloth {
    let mut c = flat_cloth();
    for (p, &l) in c.positions.iter_mut().zip(&c.labels) {
        if l == 1 {
            p[1] = -p[1];
            p[2] += 0.0075;
        }
    }
    c
}
