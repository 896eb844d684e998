//! Errors at the library's boundaries: loading scenes and images, writing images.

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
    Environment(#[from] crate::scene::EnvironmentError),
}

/// Why an image could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    #[error("{}: {reason}", path.display())]
    Io { path: PathBuf, reason: String },
    #[error("{}: unsupported image format (use .exr or .png)", path.display())]
    UnsupportedFormat { path: PathBuf },
    #[error("{}: image is {got_w}x{got_h}, expected {want_w}x{want_h}", path.display())]
    SizeMismatch {
        path: PathBuf,
        got_w: u32,
        got_h: u32,
        want_w: u32,
        want_h: u32,
    },
}
