//! `halffold._core`: the Python bindings of the HalfFold simulator (`halffold-env`).
//!
//! Private to the `halffold` package, which wraps it in Gymnasium's API. Everything exported is
//! listed in the `#[pymodule]` below; conversions live in `conv.rs`, the error mapping (and the
//! exception classes) in `errors.rs`. The work itself is `halffold_env::ObservedEnv` and
//! `halffold_env::Batch`: these files only convert.

mod agents;
mod conv;
mod env;
mod errors;
mod nn;
mod vector;

use pyo3::prelude::*;

/// PEP 440 spelling of a Cargo version (`0.1.0-alpha.1` -> `0.1.0a1`).
fn pep440(version: &str) -> String {
    match version.split_once('-') {
        None => version.to_string(),
        Some((base, pre)) => {
            let pre = pre.replace("alpha", "a").replace("beta", "b").replace('.', "");
            format!("{base}{pre}")
        }
    }
}

/// The HalfFold simulator (Rust): `Env`, `Batch`, the config presets and the planners.
#[pymodule]
mod _core {
    use pyo3::prelude::*;

    #[pymodule_export]
    use crate::env::Env;
    #[pymodule_export]
    use crate::vector::Batch;

    /// The env id and simulator version carried by results and snapshots.
    #[pymodule_export]
    const ENV_VERSION: &str = halffold_env::ENV_VERSION;

    /// Names of the config presets.
    #[pymodule_export]
    const PRESETS: [&str; 2] = halffold_env::PRESETS;

    /// The observation modes.
    #[pymodule_export]
    const OBS_MODES: [&str; 5] = halffold_env::OBS_MODES;

    /// `info["is_success"]`: the final IoU is at least this.
    #[pymodule_export]
    const SUCCESS_IOU: f32 = halffold_env::SUCCESS_IOU;

    /// The cloth fields a reset cannot change (they fix the observation space).
    #[pymodule_export]
    const GEOMETRY_FIELDS: [&str; 7] = halffold_env::GEOMETRY_FIELDS;

    /// The one palette of every picture (cameras, compositor, `halffold.render`): `(name, rgb)`.
    #[pymodule_export]
    const PALETTE: [(&str, [u8; 3]); 11] = halffold_env::PALETTE.entries();

    /// The full config of a preset (`"default"` or `"reference"`), as a dict.
    #[pyfunction]
    fn preset<'py>(py: Python<'py>, name: &str) -> crate::errors::BindResult<Bound<'py, PyAny>> {
        let config = halffold_env::EnvConfig::preset(name)?;
        Ok(crate::conv::to_py(py, &config)?)
    }

    /// The default perception config of the camera observation modes, as a dict.
    #[pyfunction]
    fn perception_default(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
        crate::conv::to_py(py, &halffold_env::PerceptionConfig::default())
    }

    /// The simulator's version string (`HalfFold-v0/halffold-env x.y.z`).
    #[pyfunction]
    fn simulator_version() -> String {
        halffold_env::version()
    }

    /// The parts of the `particles_flat` vector of `particles` P, in order: `(name, length)`
    /// (points 3 P, labels P, gripper 3, place 3, step 1).
    #[pyfunction]
    fn flat_layout(particles: usize) -> Vec<(&'static str, usize)> {
        halffold_env::ParticleObs::flat_layout(particles).to_vec()
    }

    /// Panics inside the simulator's call wrapper, for the test suite: the panic must come out
    /// as `halffold.InternalError`, not as pyo3's `PanicException`.
    #[pyfunction]
    fn _panic_for_tests(py: Python<'_>, message: String) -> crate::errors::BindResult<()> {
        crate::errors::enter(py, move || -> halffold_env::Result<()> { panic!("{message}") })
    }

    #[pymodule_init]
    fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
        m.add("__version__", crate::pep440(env!("CARGO_PKG_VERSION")))?;
        crate::add_constants(m)?;
        crate::errors::register(m)?;
        crate::agents::register(m)?;
        crate::nn::register(m)
    }
}

/// The simulator's constants whose values are data (floats as their shortest f32 spelling, as
/// the config's JSON has them: `0.08`, not `0.07999999821186066`).
fn add_constants(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let variations = std::collections::BTreeMap::from([
        ("pose", halffold_env::Variations::pose()),
        ("size", halffold_env::Variations::size()),
    ]);
    // The paper's variations: stiffness ranges, the pose set's largest rotation, the size set.
    m.add("PAPER_VARIATIONS", conv::to_py(py, &variations)?)?;
    // The 7-vertex pants outline of the generalization track (metres, counter-clockwise).
    m.add("PANTS_OUTLINE", conv::to_py(py, &halffold_env::pants_outline())?)?;
    // The paper's apex height of the Triangular path, in metres.
    m.add("TRIANGULAR_HEIGHT", conv::to_py(py, &halffold_baselines::TRIANGULAR_HEIGHT)?)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::pep440;

    #[test]
    fn versions_follow_pep440() {
        assert_eq!(pep440("0.1.0"), "0.1.0");
        assert_eq!(pep440("0.1.0-alpha.1"), "0.1.0a1");
        assert_eq!(pep440("1.2.0-rc.2"), "1.2.0rc2");
    }
}
