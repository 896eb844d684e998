//! Why a scene could not be loaded: the one error of the loader and of
//! lighting a loaded scene, each variant naming the file.

use super::EnvironmentError;
use std::path::PathBuf;

/// Why a scene could not be loaded. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The reason is in the message, and so not also a `source`: a
    /// binary printing the error's chain would say it twice.
    #[error("{}: cannot read file: {reason}", path.display())]
    Io { path: PathBuf, reason: std::io::Error },
    #[error("{}: not a valid glTF 2.0 file: {reason}", path.display())]
    Parse { path: PathBuf, reason: String },
    #[error("{}: requires glTF extension(s) this renderer does not support: {names}", path.display())]
    UnsupportedExtension { path: PathBuf, names: String },
    #[error("{}: {reason}", path.display())]
    Invalid { path: PathBuf, reason: String },
    /// The environment map asked for could not be used (it names its file).
    #[error(transparent)]
    Environment(#[from] EnvironmentError),
}
