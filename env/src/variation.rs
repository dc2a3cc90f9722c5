//! The paper's cloth variations as a seeded sampler: one seed gives one cloth. It is the one
//! sampler of randomised cloths: `EnvConfig::randomize` draws through it at every reset.
//!
//! Physical parameters and the pose can change per reset (`EnvConfig::randomize`, reset
//! options); a size changes the particle count and so the observation shapes, so a sampled size
//! makes a new environment: `HalfFold::new(variations.sample(&base, seed))`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::config::{ClothConfig, EnvConfig, RandomizeConfig};
use crate::error::{Error, Result};

/// The rectangles of the paper's size variation, width x height in metres (20 x 30, 17 x 25 and
/// 28 x 20 cm).
pub const PAPER_SIZES: [[f32; 2]; 3] = [[0.20, 0.30], [0.17, 0.25], [0.28, 0.20]];

/// Which of the paper's variations to draw.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Variations {
    /// Range of `elastic` in N/m, or `None` to keep the base value (default [20, 100]).
    pub elastic: Option<[f32; 2]>,
    /// Range of `bending` in N/m, or `None` to keep the base value (default [20, 100]).
    pub bending: Option<[f32; 2]>,
    /// Largest rotation about the table normal in degrees (default 0; the paper's pose set uses 45).
    pub rotation: f32,
    /// Sizes to pick from, width x height in metres (default none: keep the base size).
    pub sizes: Vec<[f32; 2]>,
}

impl Default for Variations {
    fn default() -> Self {
        Self { elastic: Some([20.0, 100.0]), bending: Some([20.0, 100.0]), rotation: 0.0, sizes: vec![] }
    }
}

impl Variations {
    /// The paper's pose variation: the physical parameters and a rotation within ±45°.
    pub fn pose() -> Self {
        Self { rotation: 45.0, ..Self::default() }
    }

    /// The paper's size variation: the physical parameters and one of [`PAPER_SIZES`].
    pub fn size() -> Self {
        Self { sizes: PAPER_SIZES.to_vec(), ..Self::default() }
    }

    /// The physical parameters and rotation that [`RandomizeConfig`] draws per reset.
    pub(crate) fn of_randomize(r: &RandomizeConfig) -> Self {
        Self { elastic: Some(r.elastic), bending: Some(r.bending), rotation: r.rotation, sizes: vec![] }
    }

    /// Draws the physical parameters into `cloth` (those with a range) and returns the drawn
    /// rotation (when `rotation > 0`), in that order from `rng`. The ranges must be valid.
    pub(crate) fn draw<R: Rng + ?Sized>(&self, rng: &mut R, cloth: &mut ClothConfig) -> Option<f32> {
        for (range, field) in [(self.elastic, &mut cloth.elastic), (self.bending, &mut cloth.bending)] {
            if let Some([lo, hi]) = range {
                *field = rng.random_range(lo..=hi);
            }
        }
        (self.rotation > 0.0).then(|| rng.random_range(-self.rotation..=self.rotation))
    }

    /// The config of cloth `seed`: `base` with the drawn values, validated.
    pub fn sample(&self, base: &EnvConfig, seed: u64) -> Result<EnvConfig> {
        for (name, range) in [("elastic", self.elastic), ("bending", self.bending)] {
            if let Some(range) = range {
                check_range(&format!("variations.{name}"), range)?;
            }
        }
        if !(0.0..=180.0).contains(&self.rotation) {
            return Err(Error::config("variations.rotation", format!("must be in [0, 180], got {}", self.rotation)));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut config = base.clone();
        if let Some(rotation) = self.draw(&mut rng, &mut config.cloth) {
            config.pose.rotation = rotation;
        }
        if !self.sizes.is_empty() {
            let [width, height] = self.sizes[rng.random_range(0..self.sizes.len())];
            config.cloth.width = width;
            config.cloth.height = height;
            // Keep the default lattice spacing (0.20 m / 24) whatever the width.
            config.cloth.resolution = ((width / (0.2 / 24.0)).round() as usize + 1).max(3);
        }
        config.validate()?;
        Ok(config)
    }
}

/// Checks that `range` is `[lo, hi]` with `0 < lo <= hi`, naming `field`.
pub(crate) fn check_range(field: &str, [lo, hi]: [f32; 2]) -> Result<()> {
    if lo.is_finite() && hi.is_finite() && 0.0 < lo && lo <= hi {
        Ok(())
    } else {
        Err(Error::config(field, format!("must be a range [lo, hi] with 0 < lo <= hi, got [{lo}, {hi}]")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::HalfFold;

    #[test]
    fn one_seed_gives_one_cloth() {
        let base = EnvConfig::default();
        let v = Variations { rotation: 45.0, sizes: PAPER_SIZES.to_vec(), ..Variations::default() };
        assert_eq!(v.sample(&base, 7).unwrap(), v.sample(&base, 7).unwrap());
        let configs: Vec<_> = (0..20).map(|s| v.sample(&base, s).unwrap()).collect();
        assert!(configs.iter().any(|c| c != &configs[0]));
        for c in &configs {
            assert!((20.0..=100.0).contains(&c.cloth.elastic) && (20.0..=100.0).contains(&c.cloth.bending));
            assert!(c.pose.rotation.abs() <= 45.0);
            assert!(PAPER_SIZES.contains(&[c.cloth.width, c.cloth.height]));
        }
        // Every paper size drawn builds an environment.
        for size in PAPER_SIZES {
            let c =
                configs.iter().find(|c| [c.cloth.width, c.cloth.height] == size).expect("all sizes drawn in 20 seeds");
            HalfFold::new(c.clone()).unwrap();
        }
    }

    #[test]
    fn randomize_draws_what_the_reset_drew_before_sharing_the_sampler() {
        let r = RandomizeConfig { enabled: true, rotation: 45.0, ..RandomizeConfig::default() };
        for seed in 0..64 {
            let mut shared = ChaCha8Rng::seed_from_u64(seed);
            let mut inline = shared.clone();
            let mut cloth = ClothConfig::default();
            let rotation = Variations::of_randomize(&r).draw(&mut shared, &mut cloth).unwrap();
            // The reset's own draws, as written before `Variations` became the one sampler.
            let elastic: f32 = inline.random_range(r.elastic[0]..=r.elastic[1]);
            let bending: f32 = inline.random_range(r.bending[0]..=r.bending[1]);
            let expected: f32 = inline.random_range(-r.rotation..=r.rotation);
            assert_eq!(cloth.elastic.to_bits(), elastic.to_bits());
            assert_eq!(cloth.bending.to_bits(), bending.to_bits());
            assert_eq!(rotation.to_bits(), expected.to_bits());
            assert_eq!(shared.random::<u64>(), inline.random::<u64>(), "the stream continues alike");
        }
    }

    #[test]
    fn bad_ranges_name_their_field() {
        let v = Variations { elastic: Some([50.0, 10.0]), ..Variations::default() };
        match v.sample(&EnvConfig::default(), 0) {
            Err(Error::InvalidConfig { field, .. }) => assert_eq!(field, "variations.elastic"),
            other => panic!("{other:?}"),
        }
    }
}
