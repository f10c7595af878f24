//! # trainer — learning the policies that `onboard` flies, and exporting them
//!
//! Depends on `host-sim` (the environment) and `onboard` (the single definition of
//! observation, masks, priors and fusion).
//!
//! Now: [`quantize`] (activation calibration on host-sim rollouts, per-channel int8 weights,
//! Q31 requantization, the `.q8` blob writer), [`golden`] (an independent integer model of the
//! int8 path in plain std Rust, and golden vectors for firmware). Training (MAPPO family) is
//! the next step.
#![deny(missing_docs)]

pub mod compare;
pub mod golden;
pub mod net;
pub mod ppo;
pub mod quantize;
pub mod rollout;
pub mod train;
