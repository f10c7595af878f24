//! # host-sim — the paper's system model, and the loop that flies `onboard` in it
//!
//! A deterministic discrete-time simulator of the UAV emergency network of MA-HEAD-Net
//! (paper Sections II–III), slot order as SPEC §3 fixes it. It depends on `onboard` for
//! everything a UAV computes itself (channel formulas, masks, assignment, SP choice), so the
//! simulator enforces exactly the rules the flight controller applies; it owns what only the
//! world knows: realized SINR with actual interference, FBL decoding, traffic, energy, AoI,
//! reward. `trainer` builds on this crate.
//!
//! Modules: [`scenario`] (parameters, TOML, built-ins), [`cli`] (the shared `--scenario`/`--set`
//! flags and scenario loader), [`traffic`] (MMPP, Poisson),
//! [`fbl`] (`eq:rate`, `eq:tau_required`), [`energy`] (propulsion, `eq:energy_update`),
//! [`rng`] (seeded streams), [`sim`] (one slot), [`policy`] (the interface and the
//! heuristics), [`model`] (the float policy file the f32 path flies),
//! [`summary`] (the figures of an episode), [`run`] (episodes, run summaries, the table),
//! [`trace`] (JSON Lines).
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod cli;
pub mod energy;
pub mod fbl;
pub mod model;
pub mod policy;
pub mod rng;
pub mod run;
pub mod scenario;
pub mod sim;
pub mod summary;
pub mod trace;
pub mod traffic;
pub mod view;
