//! `host-sim view TRACE`: see a flight. Reads one episode of a trace (`read`, streamed with a
//! progress bar) and draws it as a PNG (`png`), a self-contained replay page (`html`) or an
//! MCAP file for Foxglove (`foxglove`). Every output is written to a temporary file beside
//! its target and renamed into place, so a refusal or a failure leaves no partial file.

pub mod foxglove;
pub mod html;
pub mod png;
pub mod read;
pub mod style;

use std::path::{Path, PathBuf};

/// Why `view` stopped.
#[derive(Debug)]
pub enum ViewError {
    /// The trace could not be opened.
    Open(PathBuf, std::io::Error),
    /// The trace is not one, or not whole, or lacks the episode.
    Read(PathBuf, read::ReadError),
    /// The picture could not be written.
    Write(PathBuf, String),
}

impl std::fmt::Display for ViewError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ViewError::Open(p, e) => write!(f, "{}: {e}", p.display()),
            ViewError::Read(p, e) => write!(f, "{}: {e}", p.display()),
            ViewError::Write(p, e) => write!(f, "{}: {e}", p.display()),
        }
    }
}

impl std::error::Error for ViewError {}

/// Reads episode `episode` of `trace`, telling `progress` (bytes read, file size) as it goes.
pub fn load(
    trace: &Path,
    episode: u64,
    progress: impl FnMut(u64),
) -> Result<read::Episode, ViewError> {
    let f = std::fs::File::open(trace).map_err(|e| ViewError::Open(trace.into(), e))?;
    read::read_episode(std::io::BufReader::new(f), episode, progress)
        .map_err(|e| ViewError::Read(trace.into(), e))
}

/// Draws `ep` into `out` through a temporary file renamed into place.
pub fn write_png(ep: &read::Episode, out: &Path) -> Result<(), ViewError> {
    let name = out.file_name().map(|n| n.to_string_lossy().into_owned());
    // The bitmap backend picks the format from the extension: keep `.png` last.
    let tmp = out.with_file_name(format!(".{}.partial.png", name.unwrap_or_default()));
    let fail = |e: String| {
        let _ = std::fs::remove_file(&tmp);
        ViewError::Write(out.into(), e)
    };
    png::draw(ep, &tmp).map_err(fail)?;
    std::fs::rename(&tmp, out).map_err(|e| fail(e.to_string()))
}

/// Writes `out` through a temporary file beside it (named `.NAME.partial.EXT`) that `fill`
/// writes and that is renamed into place only when `fill` succeeds.
fn atomically<T>(
    out: &Path,
    fill: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> Result<T, String>,
) -> Result<T, ViewError> {
    let name = out.file_name().map(|n| n.to_string_lossy().into_owned());
    let ext = out.extension().map(|e| e.to_string_lossy().into_owned());
    let tmp = out.with_file_name(format!(
        ".{}.partial.{}",
        name.unwrap_or_default(),
        ext.unwrap_or_default()
    ));
    let fail = |e: String| {
        let _ = std::fs::remove_file(&tmp);
        ViewError::Write(out.into(), e)
    };
    let file = std::fs::File::create(&tmp).map_err(|e| fail(e.to_string()))?;
    let mut w = std::io::BufWriter::new(file);
    let v = fill(&mut w).map_err(fail)?;
    use std::io::Write;
    w.flush().map_err(|e| fail(e.to_string()))?;
    drop(w);
    std::fs::rename(&tmp, out).map_err(|e| fail(e.to_string()))?;
    Ok(v)
}

/// Writes the replay page of `ep` into `out` through a temporary file renamed into place.
pub fn write_html(ep: &read::Episode, out: &Path) -> Result<(), ViewError> {
    atomically(out, |w| html::write(ep, w))
}

/// Writes `ep` as MCAP into `out` through a temporary file renamed into place; returns the
/// messages per topic.
pub fn write_mcap(ep: &read::Episode, out: &Path) -> Result<foxglove::Counts, ViewError> {
    atomically(out, |w| foxglove::write(ep, w))
}
