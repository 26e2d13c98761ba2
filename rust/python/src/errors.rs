//! The one place where the core's errors become Python exceptions (the
//! classes of `stochpore.errors`, imported when first raised).

use pyo3::exceptions::{PyFileNotFoundError, PyKeyboardInterrupt, PyOSError, PyPermissionError};
use pyo3::prelude::*;
use stochpore_core::Error;

pyo3::import_exception!(stochpore.errors, SceneError);
pyo3::import_exception!(stochpore.errors, SimulationError);

/// A core error on its way to Python, or a Python error met on the way. The
/// orphan rule forbids `From<stochpore_core::Error> for PyErr` here, so, as
/// polars' `PyPolarsErr` does, every function returns this and pyo3 converts it.
pub enum PyError {
    Core(Error),
    Py(PyErr),
}

impl From<Error> for PyError {
    fn from(e: Error) -> Self {
        PyError::Core(e)
    }
}

impl From<PyErr> for PyError {
    fn from(e: PyErr) -> Self {
        PyError::Py(e)
    }
}

impl From<pythonize::PythonizeError> for PyError {
    fn from(e: pythonize::PythonizeError) -> Self {
        PyError::Py(e.into())
    }
}

impl From<PyError> for PyErr {
    fn from(e: PyError) -> PyErr {
        let e = match e {
            PyError::Py(e) => return e,
            PyError::Core(e) => e,
        };
        let msg = e.to_string();
        match e {
            Error::Invalid { .. } | Error::Parse(_) | Error::UnknownBuiltin { .. } => {
                SceneError::new_err(msg)
            }
            Error::Io { source, .. } => match source.kind() {
                std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(msg),
                std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(msg),
                _ => PyOSError::new_err(msg),
            },
            Error::NonFinite { .. } => SimulationError::new_err(msg),
            Error::Cancelled => PyKeyboardInterrupt::new_err(msg),
            Error::Output { .. } => PyOSError::new_err(msg),
        }
    }
}

pub type Res<T> = Result<T, PyError>;
