//! Typed errors of the crate.

use std::path::PathBuf;

/// Everything that can go wrong when building, reading or writing a mesh or a correspondence.
///
/// File errors carry the path and, where the problem sits on a line, the 1-based line number.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The operating system refused to open, read or write a file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The file's content does not follow its format.
    #[error("{path}:{line}: {message}")]
    Parse {
        /// The file (or `<memory>` for in-memory input).
        path: PathBuf,
        /// 1-based line number (0 when the problem is not on one line, e.g. binary payloads).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The extension names no format we read or write.
    #[error("{path}: unknown mesh format (expected .off, .ply or .obj)")]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
    /// The extension and the content disagree.
    #[error("{path}: the extension says {expected} but the content looks like {found}")]
    FormatMismatch {
        /// The file.
        path: PathBuf,
        /// Format named by the extension.
        expected: &'static str,
        /// What the first bytes look like.
        found: &'static str,
    },
    /// A face refers to a vertex that does not exist.
    #[error("face {face} refers to vertex {vertex}, but the mesh has {n_vertices} vertices")]
    IndexOutOfRange {
        /// 0-based face index.
        face: usize,
        /// The offending (0-based) vertex index.
        vertex: i64,
        /// Number of vertices.
        n_vertices: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate {value}")]
    NonFinite {
        /// 0-based vertex index.
        vertex: usize,
        /// The offending value.
        value: f64,
    },
    /// The mesh has no faces or no vertices where some are needed.
    #[error("the mesh is empty ({what})")]
    Empty {
        /// What is missing.
        what: &'static str,
    },
    /// A ground-truth or map file is inconsistent with the meshes it refers to.
    #[error("{path}:{line}: {message}")]
    Correspondence {
        /// The file.
        path: PathBuf,
        /// 1-based line number (0 when not on a line).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A mesh cannot be written in the requested form.
    #[error("cannot write {path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

impl MeshError {
    /// Attaches a path to an I/O error.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        MeshError::Io {
            path: path.into(),
            source,
        }
    }

    pub(crate) fn parse(path: &std::path::Path, line: usize, message: impl Into<String>) -> Self {
        MeshError::Parse {
            path: path.to_path_buf(),
            line,
            message: message.into(),
        }
    }
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, MeshError>;
