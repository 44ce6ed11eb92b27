//! Library errors as Python exceptions, with the command line's one-line messages.
//!
//! The exception classes live in the pure-Python module `spatialmaps._errors` (so that they can
//! derive from two bases: `InputError` is also a `ValueError`, `FileError` an `OSError`,
//! `ComputationError` a `RuntimeError`); this module raises them by name.

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// Which Python exception class an error becomes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Input that cannot be used: malformed arrays or files, inconsistent ground truth, a mesh
    /// refused for its problems, unknown options (`spatialmaps.InputError`, a `ValueError`).
    Input,
    /// The operating system refused a file (`spatialmaps.FileError`, an `OSError`).
    File,
    /// An algorithm failed on valid input: no convergence, an infeasible support
    /// (`spatialmaps.ComputationError`, a `RuntimeError`).
    Computation,
}

impl Kind {
    fn class_name(self) -> &'static str {
        match self {
            Kind::Input => "InputError",
            Kind::File => "FileError",
            Kind::Computation => "ComputationError",
        }
    }
}

/// An error on its way to Python: its kind and the one-line message.
#[derive(Debug)]
pub struct Error {
    /// Which exception class.
    pub kind: Kind,
    /// The message, as `spatialmaps` prints it after `spatialmaps: error: `.
    pub message: String,
}

/// `Result` with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An error of `kind` with a message.
    pub fn new(kind: Kind, message: impl Into<String>) -> Error {
        Error {
            kind,
            message: message.into(),
        }
    }

    /// An [`Kind::Input`] error.
    pub fn input(message: impl Into<String>) -> Error {
        Error::new(Kind::Input, message)
    }

    /// An error of `kind` whose message is the chain of `e`'s causes on one line.
    pub fn from_chain(kind: Kind, e: &(dyn std::error::Error + 'static)) -> Error {
        Error::new(kind, one_line(e))
    }

    /// The same error with `context: ` in front of its message (as the CLI's
    /// `with_context`).
    pub fn context(mut self, context: impl std::fmt::Display) -> Error {
        let c = context.to_string();
        if !self.message.contains(&c) {
            self.message = format!("{c}: {}", self.message);
        }
        self
    }
}

/// The chain of causes of `e` on one line, without repeating a cause its parent already shows:
/// exactly what the `spatialmaps` binary prints after `spatialmaps: error: `.
pub fn one_line(e: &(dyn std::error::Error + 'static)) -> String {
    let mut msg = String::new();
    let mut cur: Option<&(dyn std::error::Error + 'static)> = Some(e);
    while let Some(c) = cur {
        let s = c.to_string();
        if !msg.contains(&s) {
            if !msg.is_empty() {
                msg.push_str(": ");
            }
            msg.push_str(&s);
        }
        cur = c.source();
    }
    msg
}

impl From<meshio::MeshError> for Error {
    fn from(e: meshio::MeshError) -> Self {
        let kind = match e {
            meshio::MeshError::Io { .. } => Kind::File,
            _ => Kind::Input,
        };
        Error::from_chain(kind, &e)
    }
}

impl From<spectral::SpectralError> for Error {
    fn from(e: spectral::SpectralError) -> Self {
        use spectral::SpectralError as S;
        let kind = match e {
            S::EmptyMesh | S::ZeroMass { .. } | S::InvalidArgument(_) | S::Descriptor(_) => {
                Kind::Input
            }
            _ => Kind::Computation,
        };
        Error::from_chain(kind, &e)
    }
}

impl From<geodesics::GeodesicError> for Error {
    fn from(e: geodesics::GeodesicError) -> Self {
        Error::from_chain(Kind::Input, &e)
    }
}

impl From<eval::EvalError> for Error {
    fn from(e: eval::EvalError) -> Self {
        Error::from_chain(Kind::Input, &e)
    }
}

impl From<pipeline::PipelineError> for Error {
    fn from(e: pipeline::PipelineError) -> Self {
        Error::from_chain(Kind::Computation, &e)
    }
}

impl From<Error> for PyErr {
    fn from(e: Error) -> PyErr {
        Python::attach(|py| {
            let class = py
                .import("spatialmaps._errors")
                .and_then(|m| m.getattr(e.kind.class_name()));
            match class.and_then(|c| c.call1((e.message.clone(),))) {
                Ok(instance) => PyErr::from_value(instance),
                // the package's Python part is missing (the native module imported alone)
                Err(_) => match e.kind {
                    Kind::Computation => PyRuntimeError::new_err(e.message),
                    _ => PyValueError::new_err(e.message),
                },
            }
        })
    }
}
