//! Results carry a version: a change of physics that changes results must bump `ENV_VERSION`.
//!
//! This test pins a fingerprint of one Triangular fold (every particle's final f32 bits) to the
//! version that produced it. If it fails after a change to the solver, the change altered
//! results: bump `ENV_VERSION` (published numbers no longer compare) and record the new
//! fingerprint here.

mod common;

use halffold_env::prelude::*;
use halffold_env::ENV_VERSION;

/// FNV-1a over the positions' bits.
fn fingerprint(env: &HalfFold) -> u64 {
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    for v in env.positions().iter().flatten() {
        for byte in v.to_bits().to_le_bytes() {
            hash = (hash ^ byte as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }
    hash
}

const FINGERPRINTS: &[(&str, u64)] = &[("HalfFold-v0", 0x2b54_9128_3164_0951)];

#[test]
fn the_triangular_fold_matches_its_versions_fingerprint() {
    let mut env = HalfFold::new(EnvConfig::default()).unwrap();
    common::fold_triangular(&mut env, 0);
    let found = fingerprint(&env);
    let expected = FINGERPRINTS.iter().find(|(v, _)| *v == ENV_VERSION).map(|(_, h)| *h);
    assert_eq!(expected, Some(found), "results changed under {ENV_VERSION}: bump the version (found {found:#018x})");
}
