//! The one place where simulator errors and panics become Python exceptions.
//!
//! The exception classes live in `halffold/exceptions.py` (so they carry Python docstrings and
//! several bases, e.g. `ConfigError(HalfFoldError, ValueError)`); this file maps each
//! [`halffold_env::Error`] variant to one of them, and wraps every long call in [`enter`], which
//! releases the GIL and turns a Rust panic into `halffold.InternalError`.

use std::panic::{catch_unwind, AssertUnwindSafe};

use halffold_env::Error;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyType};


static CONFIG_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static ACTION_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static EPISODE_OVER_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static SNAPSHOT_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static INTERNAL_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// Builds an instance of `halffold.exceptions.<name>(message, **attrs)`, falling back to a
/// builtin exception when the Python package is not importable (a bare `_core` build).
fn raise(
    py: Python<'_>,
    cell: &'static PyOnceLock<Py<PyType>>,
    name: &str,
    message: String,
    attrs: &[(&str, Option<Py<PyAny>>)],
    fallback_value_error: bool,
) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let ty = cell.import(py, "halffold.exceptions", name)?;
        let kwargs = PyDict::new(py);
        for (key, value) in attrs {
            kwargs.set_item(key, value)?;
        }
        let instance = ty.call((message.clone(),), Some(&kwargs))?;
        Ok(PyErr::from_value(instance))
    };
    match build() {
        Ok(err) => err,
        Err(_) if fallback_value_error => PyValueError::new_err(message),
        Err(_) => PyRuntimeError::new_err(message),
    }
}

/// Maps a simulator error to its Python exception.
pub fn to_pyerr(py: Python<'_>, err: Error) -> PyErr {
    to_pyerr_in(py, err, None)
}

/// Maps a simulator error to its Python exception; `env` names the batch member it came from.
pub fn to_pyerr_in(py: Python<'_>, err: Error, env: Option<usize>) -> PyErr {
    let prefix = env.map(|i| format!("env {i}: ")).unwrap_or_default();
    let message = format!("{prefix}{err}");
    let some = |v: Py<PyAny>| Some(v);
    match err {
        Error::InvalidConfig { field, reason } => raise(
            py,
            &CONFIG_ERROR,
            "ConfigError",
            message,
            &[
                ("field", some(field.into_pyobject(py).expect("str").into_any().unbind())),
                ("reason", some(reason.into_pyobject(py).expect("str").into_any().unbind())),
            ],
            true,
        ),
        Error::Parse { what: "snapshot", .. } | Error::InvalidSnapshot(_) => {
            raise(py, &SNAPSHOT_ERROR, "SnapshotError", message, &[], true)
        }
        Error::Parse { .. } => raise(py, &CONFIG_ERROR, "ConfigError", message, &[], true),
        Error::InvalidAction { index, .. } => raise(
            py,
            &ACTION_ERROR,
            "ActionError",
            message,
            &[("index", some(index.into_pyobject(py).expect("int").into_any().unbind()))],
            true,
        ),
        Error::EpisodeOver => raise(py, &EPISODE_OVER_ERROR, "EpisodeOverError", message, &[], false),
    }
}

/// `halffold.InternalError` for a caught panic or a broken invariant of the bindings.
pub fn internal(py: Python<'_>, message: String) -> PyErr {
    raise(py, &INTERNAL_ERROR, "InternalError", message, &[], false)
}

/// Runs `f` with the GIL released and maps its outcome: a simulator error becomes its
/// `HalfFoldError` subclass, a panic becomes `halffold.InternalError`. Every call into the
/// simulator that may take long goes through here.
pub fn enter<T, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    F: Send + FnOnce() -> halffold_env::Result<T>,
    T: Send,
{
    match py.detach(|| catch_unwind(AssertUnwindSafe(f))) {
        Ok(Ok(value)) => Ok(value),
        Ok(Err(err)) => Err(to_pyerr(py, err)),
        Err(panic) => Err(internal(py, format!("the simulator panicked: {}", panic_message(&*panic)))),
    }
}

/// Like [`enter`], for work that reports errors already mapped (batched calls).
pub fn enter_py<T, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    F: Send + FnOnce() -> T,
    T: Send,
{
    match py.detach(|| catch_unwind(AssertUnwindSafe(f))) {
        Ok(value) => Ok(value),
        Err(panic) => Err(internal(py, format!("the simulator panicked: {}", panic_message(&*panic)))),
    }
}

fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = panic.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = panic.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic payload".to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn panic_messages_are_recovered() {
        let p = catch_unwind(|| panic!("boom {}", 1)).unwrap_err();
        assert_eq!(panic_message(&*p), "boom 1");
        let p = catch_unwind(|| panic!("static")).unwrap_err();
        assert_eq!(panic_message(&*p), "static");
    }
}
