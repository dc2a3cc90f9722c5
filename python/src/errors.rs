//! The one error mapping, in the style of polars' `PyPolarsErr`: every binding returns
//! `Result<T, PyHalfFoldErr>`, so `?` works on the simulator's and the planner's errors, and each
//! becomes its `halffold.HalfFoldError` subclass (by variant, never by message), carrying the
//! field, component or batch index it concerns. [`enter`] releases the GIL around long work and
//! turns a Rust panic into `halffold.InternalError`.
//!
//! The exception classes are defined once, in `exceptions.py` beside this file, and built into
//! `_core` when it loads (they need Python's multiple inheritance: `ConfigError` is also a
//! `ValueError`), so the native module never imports from the package above it.

use std::ffi::CString;
use std::panic::{catch_unwind, AssertUnwindSafe};

use halffold_env::Error;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyType};

/// The Python source of the exception classes.
const EXCEPTIONS_PY: &str = include_str!("exceptions.py");

static CLASSES: PyOnceLock<Py<PyModule>> = PyOnceLock::new();

/// The module holding the exception classes (built on first use).
fn classes(py: Python<'_>) -> PyResult<&Bound<'_, PyModule>> {
    CLASSES
        .get_or_try_init(py, || {
            let code = CString::new(EXCEPTIONS_PY).expect("no NUL in the source");
            let m = PyModule::from_code(py, &code, c"halffold/_core/exceptions.py", c"halffold._core.exceptions")?;
            Ok(m.unbind())
        })
        .map(|m| m.bind(py))
}

/// Adds the exception classes (the source's `__all__`) to `_core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let classes = classes(m.py())?;
    for name in classes.getattr("__all__")?.try_iter()? {
        let name: String = name?.extract()?;
        m.add(name.as_str(), classes.getattr(name.as_str())?)?;
    }
    Ok(())
}

/// An error on its way to Python.
#[derive(Debug)]
pub enum PyHalfFoldErr {
    /// A simulator error.
    Env(Error),
    /// A planner error.
    Agents(halffold_agents::Error),
    /// A caught panic or a broken invariant of the bindings.
    Internal(String),
    /// An exception already raised in Python.
    Python(PyErr),
}

/// `Result` of a binding.
pub type BindResult<T> = Result<T, PyHalfFoldErr>;

impl From<Error> for PyHalfFoldErr {
    fn from(e: Error) -> Self {
        Self::Env(e)
    }
}

impl From<halffold_agents::Error> for PyHalfFoldErr {
    fn from(e: halffold_agents::Error) -> Self {
        match e {
            halffold_agents::Error::Env(e) => Self::Env(e),
            other => Self::Agents(other),
        }
    }
}

impl From<PyErr> for PyHalfFoldErr {
    fn from(e: PyErr) -> Self {
        Self::Python(e)
    }
}

impl From<numpy::AsSliceError> for PyHalfFoldErr {
    fn from(e: numpy::AsSliceError) -> Self {
        Self::Internal(e.to_string())
    }
}

impl From<PyHalfFoldErr> for PyErr {
    fn from(e: PyHalfFoldErr) -> PyErr {
        Python::attach(|py| e.into_pyerr(py))
    }
}

/// Keyword attributes of an exception instance.
type Attrs<'py> = Vec<(&'static str, Bound<'py, PyAny>)>;

impl PyHalfFoldErr {
    fn into_pyerr(self, py: Python<'_>) -> PyErr {
        let (class, message, attrs, env) = match self {
            Self::Python(e) => return e,
            Self::Internal(m) => ("InternalError", m, vec![], None),
            Self::Env(e) => {
                let message = e.to_string();
                let env = match &e {
                    Error::InEnv { index, .. } => Some(*index),
                    _ => None,
                };
                let (class, attrs) = env_class(py, e.root());
                (class, message, attrs, env)
            }
            Self::Agents(e) => {
                let message = e.to_string();
                let (class, attrs): (&str, Attrs<'_>) = match e {
                    halffold_agents::Error::InvalidConfig { field, reason } => {
                        ("ConfigError", vec![("field", str_of(py, &field)), ("reason", str_of(py, &reason))])
                    }
                    halffold_agents::Error::Shape { what, .. } => ("ConfigError", vec![("field", str_of(py, what))]),
                    halffold_agents::Error::Protocol(_) => ("PlannerError", vec![]),
                    halffold_agents::Error::Env(e) => env_class(py, e.root()),
                };
                (class, message, attrs, None)
            }
        };
        build(py, class, message, attrs, env).unwrap_or_else(|e| e)
    }
}

/// The exception class and attributes of a simulator error.
fn env_class<'py>(py: Python<'py>, e: &Error) -> (&'static str, Attrs<'py>) {
    match e {
        Error::InvalidConfig { field, reason } => {
            ("ConfigError", vec![("field", str_of(py, field)), ("reason", str_of(py, reason))])
        }
        Error::Parse { what: "snapshot", .. } | Error::InvalidSnapshot(_) => ("SnapshotError", vec![]),
        Error::Parse { .. } => ("ConfigError", vec![]),
        Error::InvalidAction { index, .. } => {
            ("ActionError", vec![("index", index.into_pyobject(py).expect("ints convert").into_any())])
        }
        Error::ActionShape { .. } => ("ActionError", vec![]),
        Error::EpisodeOver => ("EpisodeOverError", vec![]),
        Error::InEnv { source, .. } => env_class(py, source.root()),
    }
}

fn str_of<'py>(py: Python<'py>, s: &str) -> Bound<'py, PyAny> {
    s.into_pyobject(py).expect("strs convert").into_any()
}

/// `class(message, **attrs)`, with `env` set when the error names a batch member.
fn build(py: Python<'_>, class: &str, message: String, attrs: Attrs<'_>, env: Option<usize>) -> PyResult<PyErr> {
    let ty = classes(py)?.getattr(class)?.cast_into::<PyType>()?;
    let kwargs = PyDict::new(py);
    for (key, value) in attrs {
        kwargs.set_item(key, value)?;
    }
    let instance = ty.call((message,), Some(&kwargs))?;
    if let Some(i) = env {
        instance.setattr("env", i)?;
    }
    Ok(PyErr::from_value(instance))
}

/// A broken invariant of the bindings, as `halffold.InternalError`.
pub fn internal(message: impl Into<String>) -> PyHalfFoldErr {
    PyHalfFoldErr::Internal(message.into())
}

/// Runs `f` with the GIL released; a panic becomes `halffold.InternalError`. Every call into
/// the simulator that may take long goes through here.
pub fn enter<T, E, F>(py: Python<'_>, f: F) -> BindResult<T>
where
    F: Send + FnOnce() -> Result<T, E>,
    T: Send,
    E: Send + Into<PyHalfFoldErr>,
{
    match py.detach(|| catch_unwind(AssertUnwindSafe(f))) {
        Ok(Ok(value)) => Ok(value),
        Ok(Err(err)) => Err(err.into()),
        Err(panic) => Err(internal(format!("the simulator panicked: {}", panic_message(&*panic)))),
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
