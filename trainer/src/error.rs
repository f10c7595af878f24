//! The trainer library's one error type. Every message names what failed (the file with its
//! line or field, the flag, the job) on one line; the binary prints it after `error: `.
//!
//! Wrapped errors of other crates are `transparent` (their own message, their own source), so
//! the binary's cause chain never repeats a message.

use host_sim::model::ModelError;
use host_sim::policy::PolicyError;
use host_sim::run::RunError;
use host_sim::scenario::ScenarioError;
use onboard::blob::BlobError;
use std::path::{Path, PathBuf};

/// Why a trainer operation failed.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading, writing, creating or renaming a file or directory failed.
    #[error("{}: {err}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// What the operating system said.
        err: std::io::Error,
    },
    /// A file's contents do not fit the typed struct that reads it.
    #[error("{}: {msg}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming the line or field where known.
        msg: String,
    },
    /// A tensor operation (candle) failed.
    #[error(transparent)]
    Tensor(#[from] candle_core::Error),
    /// A float policy that cannot be used.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A scenario that is not valid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A policy that cannot be built or cannot fly the scenario.
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// A simulation run failed.
    #[error(transparent)]
    Run(#[from] RunError),
    /// Serializing a value to JSON failed.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// An int8 blob that `onboard` refuses.
    #[error(transparent)]
    Blob(#[from] BlobError),
    /// Hyperparameters, dimensions or settings the trainer refuses.
    #[error("{0}")]
    Config(String),
    /// An experiment job that cannot be run or read here (another protocol or trainer, a job
    /// held by another process).
    #[error("{0}")]
    Job(String),
    /// A job another live process is running (left to it).
    #[error("{job}: being run by `{by}`; left to it")]
    Held {
        /// The job id.
        job: String,
        /// The lock holder (`<host> <pid>`).
        by: String,
    },
    /// A figure that could not be drawn.
    #[error("{0}")]
    Plot(String),
    /// A run stopped on purpose after the rounds its configuration allowed
    /// (`stop_after_rounds`), leaving its checkpoint to be resumed.
    #[error("stopped after {rounds} rounds (as asked)")]
    Stopped {
        /// Episode rounds completed.
        rounds: u64,
    },
    /// Another error, with what was being done (a job id, a flag) in front of its message.
    #[error("{what}: {err}")]
    Context {
        /// What was being done.
        what: String,
        /// What went wrong.
        err: Box<Error>,
    },
}

/// `Result` with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An [`Error::Parse`] of `path`.
    pub fn parse(path: &Path, msg: impl std::fmt::Display) -> Error {
        Error::Parse {
            path: path.to_path_buf(),
            msg: msg.to_string(),
        }
    }

    /// This error with `what: ` in front of its message ([`Error::Context`]); used where a job
    /// id or flag must lead the message.
    pub fn context(self, what: impl std::fmt::Display) -> Error {
        Error::Context {
            what: what.to_string(),
            err: Box::new(self),
        }
    }
}

/// Attaches the path to an I/O or JSON error.
pub trait At<T> {
    /// The error as an [`Error::Io`] or [`Error::Parse`] of `path`.
    fn at(self, path: &Path) -> Result<T>;
}

impl<T> At<T> for std::io::Result<T> {
    fn at(self, path: &Path) -> Result<T> {
        self.map_err(|err| Error::Io {
            path: path.to_path_buf(),
            err,
        })
    }
}

impl<T> At<T> for serde_json::Result<T> {
    fn at(self, path: &Path) -> Result<T> {
        self.map_err(|e| Error::parse(path, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_file_once() {
        let p = Path::new("out/metrics.csv");
        let e = std::fs::read("/nonexistent/metrics.csv").at(p).unwrap_err();
        let m = e.to_string();
        assert!(m.starts_with("out/metrics.csv: "), "{m}");
        assert_eq!(m.matches("metrics.csv").count(), 1, "{m}");
        let e = serde_json::from_str::<u32>("x").at(p).unwrap_err();
        assert!(matches!(e, Error::Parse { .. }));
        // Transparent wrappers keep the wrapped message and no extra source layer.
        let b = Error::from(BlobError::BadCrc);
        assert_eq!(b.to_string(), BlobError::BadCrc.to_string());
        assert!(std::error::Error::source(&b).is_none());
        assert_eq!(
            Error::Config("x".into()).context("job a").to_string(),
            "job a: x"
        );
    }
}
