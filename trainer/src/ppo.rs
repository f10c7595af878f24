//! MAPPO / HAPPO updates (paper Section IV-E; SPEC §6): GAE (`eq:GAE`), the clipped surrogate
//! with one joint ratio per agent (`eq:actor_loss`), mean entropy over the heads, the value loss
//! (`eq:value_loss`) with value normalization, advantage normalization, global gradient-norm
//! clipping and Adam with a separate learning rate for gate heads and κ (`eq:total_loss`).
//!
//! The pieces live below this module: the learner and the one schedule in [`crate::learner`],
//! the batch in [`crate::batch`], the two gradient engines in [`crate::autodiff`] and
//! [`crate::handgrad`]. Here `Learner::update` chooses the engine.

use crate::autodiff::Autodiff;
use crate::handgrad;
use candle_core::Result;

pub use crate::batch::{gae, normalize_advantages, row_layout, AgentTensors, Batch, ValueNorm};
pub use crate::hyper::{CriticInput, EntropyOn, Hyper, Profile};
pub use crate::learner::{GradientEngine, Learner, Loss, Objective, UpdateEngine};

impl Learner {
    /// One PPO update on `b`; `seed` fixes minibatch order and (HAPPO) agent order
    /// ([`crate::learner::run_schedule`]). [`Learner::engine`] decides how the gradients are
    /// computed (the hand-written engine where it has a pass for the learner,
    /// [`handgrad::supports`], else autodiff); the schedule is the same.
    pub fn update(&mut self, b: &Batch, n_uav: usize, seed: u64) -> Result<()> {
        if self.engine == UpdateEngine::Hand && handgrad::supports(self) {
            let mut e: Box<dyn GradientEngine> = match self.hand.take() {
                Some(e) => e,
                None => Box::new(handgrad::Engine::new(self)?),
            };
            let r = crate::learner::run_schedule(self, &mut *e, b, n_uav, seed);
            self.hand = Some(e);
            return r;
        }
        crate::learner::run_schedule(self, &mut Autodiff::default(), b, n_uav, seed)
    }
}
