//! # onboard — the decision runtime that flies
//!
//! `onboard` is what runs on the UAV's flight controller every slot (τ = 1 s): it turns the
//! UAV's *local view* (own state, neighbour positions, GT statuses) into masks of the feasible
//! actions, the communication-domain rule priors, and finally a decision. It is the single
//! definition of these steps: `host-sim` enforces exactly these masks, and the trainer's
//! rollouts act through exactly these functions.
//!
//! Guarantees (see ARCHITECTURE.md, "Architecture Invariants"):
//! - `#![no_std]`, no `alloc`: every buffer has a capacity fixed in [`config`].
//! - no `unsafe`, no panicking path: capacities are checked once when a [`view::LocalView`]
//!   is built; afterwards every function is total. (The optional `dsp` feature adds the
//!   `onboard-dsp` kernel crate, whose inline assembly is the project's one `unsafe`.)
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
//! [`mod@decide`] (fusion, masking, selection).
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
pub mod view;

#[cfg(test)]
mod test_rng;

pub use config::{MAX_GT, MAX_HIDDEN, MAX_INTERVALS, MAX_OBS, MAX_OUT, MAX_UAV, N_MOVES};
pub use decide::{decide, Decision, Outcome, Selection};
pub use params::{CollisionRule, Params, ParamsError};
pub use view::LocalView;
