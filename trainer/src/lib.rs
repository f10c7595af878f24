//! # trainer — learning the policies that `onboard` flies, and exporting them
//!
//! Depends on `host-sim` (the environment) and `onboard` (the single definition of
//! observation, masks, priors and fusion).
//!
//! Modules: [`error`] (the one error type), [`rollout`] (rollouts through `onboard::decide`, parallel environments),
//! [`fast`] (the rollouts' f32 networks, input-major, bit-identical to onboard's),
//! [`init`] (orthogonal initialisation), [`net`] (the gradient side in candle: actors, critic, Adam), [`hyper`] (the training profiles and their values), [`batch`] (an update's rows, advantages and targets),
//! [`learner`] (the learner and the one PPO schedule), [`autodiff`] and [`handgrad`] (its two
//! gradient engines: candle's autodiff, the reference, and the passes written by hand),
//! [`ppo`] (the MAPPO and HAPPO update, choosing the engine), [`train`] (the run: metrics, checkpoints, resume, export), [`quantize`]
//! (calibration, per-channel int8, the `.q8` writer), [`golden`] (the independent integer model
//! and firmware golden vectors), [`compare`] (f32 vs int8 agreement), [`experiment`] (the
//! paper's figures as resumable parallel jobs, their CSV and claims), [`plot`] (PNG figures).
#![deny(missing_docs)]

pub mod autodiff;
pub mod batch;
pub mod compare;
pub mod envs;
pub mod error;
pub mod experiment;
pub mod fast;
pub mod golden;
pub mod handgrad;
pub mod hyper;
pub mod init;
pub mod learner;
pub mod net;
pub mod optim;
pub mod plot;
pub mod ppo;
pub mod quantize;
pub mod rollout;
pub mod set_net;
pub mod train;
