//! Job results → the experiment's files: load ([`super::load`]), build the figures
//! ([`super::figures`]), render them ([`super::table`]). Reads only the job tree; a missing job
//! is reported, never invented.

use super::define::{Experiment, Protocol};
use super::figures::outputs;
use super::load::{gather, gather_curves};
use crate::error::{At, Result};
use std::path::{Path, PathBuf};

/// What a collection wrote and what it could not find.
#[derive(Debug, Default)]
pub struct Collected {
    /// Files written.
    pub files: Vec<PathBuf>,
    /// Jobs without results.
    pub missing: Vec<String>,
}

/// Writes every output of `exp` into `out/<exp>/` from the results made under `proto`.
pub fn collect(exp: Experiment, out: &Path, seeds: u64, proto: Protocol) -> Result<Collected> {
    let dir = out.join(exp.name());
    std::fs::create_dir_all(&dir).at(&dir)?;
    let mut c = Collected::default();
    let results = gather(exp, out, seeds, proto, &mut c.missing);
    let curves = gather_curves(exp, out, seeds);
    for o in outputs(exp, &results, &curves)? {
        c.files.push(o.write(&dir)?);
    }
    Ok(c)
}
