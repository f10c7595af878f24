//! # trainer — learning the policies that `onboard` flies
//!
//! Depends on `host-sim` (the environment) and `onboard` (the single definition of observation,
//! masks, priors and fusion). This crate is filled by the trainer issue: MAPPO-family training,
//! export of safetensors and the quantized blob, and the paper's experiment sweeps. Until then it
//! holds no code, so that nothing here pretends to train.
#![deny(missing_docs)]
