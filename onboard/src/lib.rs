//! # onboard — the decision runtime that flies
//!
//! `onboard` is what runs on the UAV's flight controller every slot (τ = 1 s): it turns the
//! UAV's *local view* (own state, neighbour positions, GT statuses) into masks of the feasible
//! actions, the communication-domain rule priors, and finally a decision. It is the single
//! definition of these steps: `host-sim` enforces exactly these masks, and the trainer's
//! rollouts act through exactly these functions.
//!
//! One slot, with a shipped model (the flight-controller guide, `docs/integration.md`, walks
//! through each step):
//!
//! ```
//! use onboard::blob::QModel;
//! use onboard::decide::{decide, GREEDY};
//! use onboard::view::{GtStatus, Neighbor};
//! use onboard::{LocalView, Params};
//! # fn mission() -> Params {
//! #     Params { monitor: onboard::MonitorParams::SHIPPED, ..Params::paper() }
//! # }
//! // Once: the mission's constants and the model (validated here, infallible afterwards).
//! let params = mission();
//! params.check().expect("mission parameters");
//! let blob = std::fs::read(concat!(
//!     env!("CARGO_MANIFEST_DIR"),
//!     "/../models/paper-k20-a1000/ma-head-net/policy.q8"
//! ))
//! .unwrap();
//! let model = QModel::new(blob.as_slice()).expect("a valid blob");
//!
//! // Every slot: what this UAV knows (own estimate, a neighbour's report, the GT uplink)...
//! let mut view = LocalView::new(0, 750.0, 500.0, 200e3);
//! view.neighbors.push(Neighbor { id: 1, x: 250.0, y: 500.0, age_slots: 0 }).unwrap();
//! for k in 0..20 {
//!     let g = GtStatus { x: 50.0 * k as f32, y: 300.0, aoi_lp_s: 12.0, aoi_sp_s: 0.5, q_lp: 1, q_sp: 0 };
//!     view.gts.push(g).unwrap();
//! }
//! // ...and the decision: GT to serve (20 = none), move (0 = hover), checkpoint interval.
//! let d = decide(&model.actor(0), &view, &params, GREEDY).unwrap().decision;
//! assert!(d.gt <= 20 && d.mv < 9 && d.interval < params.intervals.len());
//! ```
//!
//! Guarantees (see ARCHITECTURE.md, "Architecture Invariants"):
//! - `#![no_std]`, no `alloc`: every buffer has a capacity fixed in [`config`].
//! - no `unsafe`, no panicking path: capacities are checked once when a [`view::LocalView`]
//!   is built; afterwards every function is total. (The optional `dsp` feature adds the
//!   `onboard-dsp` kernel crate, whose inline assembly is the only `unsafe` a flight
//!   controller links from this workspace; ARCHITECTURE.md lists every `unsafe` site.)
//! - no clock and no RNG of its own: time is in the view, randomness comes from the caller.
//!
//! Layers, bottom up: [`real`] (the float abstraction, `libm` underneath), [`channel`]
//! (air-to-ground channel of the paper), [`moves`] (the 9 trajectory actions), [`view`]
//! (what a UAV knows), [`mask`] (coverage and `eq:action_masking`), [`assign`] (the joint
//! GT assignment of the scheduling prior), [`checkpoint`] (which SP to serve at a checkpoint),
//! [`obs`] (the normalized observation), [`prior`] (rule priors), [`mlp`] (the gated MLP, f32),
//! [`quant`] and [`blob`] (fixed-point arithmetic, the quantized model and the int8 path),
//! [`kernel`] (the int8 matrix–vector kernel: portable reference, DSP with `dsp`),
//! [`golden`] (the `GLD1` golden-vector codec shared by the host writer and the firmware),
//! [`mod@decide`] (fusion, masking, selection), [`monitor`] (runtime assurance for liveness).
#![no_std]
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod assign;
pub mod blob;
pub mod channel;
pub mod checkpoint;
pub mod config;
pub mod decide;
pub mod golden;
pub mod hil;
pub mod kernel;
pub mod mask;
pub mod mlp;
pub mod monitor;
pub mod moves;
pub mod obs;
pub mod params;
pub mod prior;
pub mod quant;
pub mod real;
pub mod setnet;
pub mod view;

#[cfg(test)]
mod test_rng;

pub use config::{MAX_GT, MAX_HIDDEN, MAX_INTERVALS, MAX_OBS, MAX_OUT, MAX_UAV, N_MOVES};
pub use decide::{decide, Decision, Outcome, Selection};
pub use params::{CollisionRule, MonitorParams, Params, ParamsError};
pub use view::LocalView;
