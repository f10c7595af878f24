//! The training protocol's values (SPEC §6): the two named profiles (`paper` = Table I,
//! `default` = the departures ARCHITECTURE.md justifies), their overrides and their checks.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// A named training protocol (SPEC §6): `paper` is Table I exactly; `default` departs from it
/// where a measured learning defect demands it (ARCHITECTURE.md, "Training profiles").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Profile {
    /// The paper's Table I protocol (κ₀ = 1, entropy 0.05 on the fused policy, one global
    /// gradient clip, critic on clipped AoI at the actor's learning rate, T terminal, the last
    /// policy exported).
    Paper,
    /// The default: strong prior at initialisation, entropy only on the learned logits, a
    /// scale-free critic with its own learning rate and clip, bootstrap at the time limit, and
    /// the exported policy chosen by greedy validation.
    Default,
}

impl Profile {
    /// Every profile, in `--help` order.
    pub const ALL: [Profile; 2] = [Profile::Default, Profile::Paper];

    /// Its CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Profile::Paper => "paper",
            Profile::Default => "default",
        }
    }

    /// The profile of a CLI name.
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == s)
    }
}

/// Which distribution the entropy bonus of `eq:actor_loss` is taken on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EntropyOn {
    /// The fused policy softmax(ζ z + (1 − ζ) κ B): rewards pushing ζ → 1 (away from the rule)
    /// whenever the prior is sharper than the learned logits.
    Fused,
    /// The learned logits alone, masked: regularizes z toward "no preference", so the fused
    /// policy toward the prior, and has no gradient on ζ or κ. For methods without priors the
    /// two are the same.
    Learned,
}

/// How the critic's global state encodes AoI (the observation `onboard` flies is unaffected).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CriticInput {
    /// AoI / Δ_th clipped at `onboard::obs::AOI_CLIP`, as the observation.
    ClippedAoi,
    /// ln(1 + AoI / Δ_th), unclipped: SP AoI stays visible beyond 10 Δ_th (where it dominates
    /// the reward) and the feature grows slowly.
    LogAoi,
}

/// The actors' network (issue 42).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NetKind {
    /// The paper's MLP over the whole observation (it reads GT k by index).
    #[default]
    Mlp,
    /// The GT-set network of `onboard::setnet`: a shared per-GT encoder, pooled context,
    /// any number of GTs up to K_max, independent of GT order.
    Set,
}

impl NetKind {
    /// Its name on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            NetKind::Mlp => "mlp",
            NetKind::Set => "set",
        }
    }

    /// By name.
    pub fn from_name(s: &str) -> Option<Self> {
        [NetKind::Mlp, NetKind::Set]
            .into_iter()
            .find(|k| k.name() == s)
    }
}

fn default_set_h1() -> usize {
    24
}

fn default_set_embed() -> usize {
    16
}

/// PPO hyperparameters and protocol choices of a [`Profile`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Hyper {
    /// The profile these values came from.
    pub profile: Profile,
    /// Actor learning rate.
    pub lr: f64,
    /// Learning rate of gate heads and κ.
    pub gate_lr: f64,
    /// Critic learning rate.
    pub critic_lr: f64,
    /// Discount γ.
    pub gamma: f64,
    /// GAE λ.
    pub lambda: f64,
    /// Clip ε.
    pub clip: f64,
    /// Entropy coefficient.
    pub entropy: f64,
    /// Coefficient c_g of the gate prior c_g mean Σ_i g_i² on the gate logits (a Gaussian
    /// prior on g, i.e. a logit-normal one on ζ centred at ½): its gradient 2 c_g g grows with
    /// |g|, so a gate can never saturate beyond recall (ARCHITECTURE.md, "The gate prior").
    /// 0 turns it off; only trained gates (MA-HEAD-Net) have it.
    #[serde(default)]
    pub gate_prior: f64,
    /// The gate heads read the actor's last hidden layer detached: their loss (surrogate
    /// through ζ, gate prior) trains the gate weights only, not the trunk the policy heads
    /// share. Only trained gates (MA-HEAD-Net) have it.
    #[serde(default)]
    pub gate_detach: bool,
    /// What the entropy bonus is taken on.
    pub entropy_on: EntropyOn,
    /// Value-loss coefficient.
    pub value: f64,
    /// Epochs per update.
    pub epochs: usize,
    /// Minibatch size.
    pub batch: usize,
    /// Transitions per update (across environments).
    pub buffer: usize,
    /// Max gradient norm of the actors (with `critic_max_grad_norm` = `None`: of everything).
    pub max_grad_norm: f64,
    /// Max gradient norm of the critic, clipped apart from the actors; `None`: one global clip
    /// over actors and critic together.
    pub critic_max_grad_norm: Option<f64>,
    /// Initial prior strength κ₀ (the paper does not give it).
    pub kappa0: f64,
    /// κ = exp(s) with s trained (a multiplicative step, always positive) instead of κ itself.
    pub log_kappa: bool,
    /// The critic's AoI features.
    pub critic_input: CriticInput,
    /// The time limit T is a truncation (bootstrap with V(s_T)), not a terminal state; energy
    /// exhaustion stays terminal.
    pub bootstrap_time_limit: bool,
    /// Export the policy with the best greedy validation objective (the initial one
    /// included), not the last one.
    pub select_best: bool,
    /// Greedy validation every this many training episodes (with `select_best`).
    pub validate_every: u64,
    /// Validation episodes (their own seed stream, apart from training and evaluation).
    pub validation_episodes: u64,
    /// Domain randomization over the fault fields in training episodes: the probability of
    /// each fault kind (a lost UAV, GNSS error, lost reports;
    /// [`crate::envs::randomized_faults`]) in an episode of a scenario that has none; 0 turns
    /// it off. Validation and evaluation episodes keep the scenario's faults.
    #[serde(default)]
    pub fault_randomization: f64,
    /// Distinct GT layouts of the training episodes, for a scenario with `layout = random`
    /// (issue 42's generalization figure): N > 0 flies fixed layouts 1…N in turn (training
    /// episode e flies `layout_seed` = 1 + e mod N; N = 1 is the paper's layout); 0 draws a
    /// fresh layout every episode. Validation and held-out evaluation episodes always draw their
    /// own, from streams no training episode uses. `trainer train` refuses it with a fixed
    /// layout.
    #[serde(default)]
    pub train_layouts: u64,
    /// The actors' network: the paper's MLP or the GT-set network (its context width is the
    /// hidden width).
    #[serde(default)]
    pub net: NetKind,
    /// The GT-set network's encoder hidden width H₁ (unused by the MLP).
    #[serde(default = "default_set_h1")]
    pub set_h1: usize,
    /// The GT-set network's embedding width E (unused by the MLP).
    #[serde(default = "default_set_embed")]
    pub set_embed: usize,
    /// Truncated-BPTT chunk length of recurrent actors (the MAPPO reference's
    /// `data_chunk_length`).
    pub bptt_chunk: usize,
}

impl Hyper {
    /// The paper's Table I protocol (SPEC §6), with κ₀ = 1.
    pub fn paper() -> Self {
        Hyper {
            profile: Profile::Paper,
            lr: 5e-5,
            gate_lr: 1e-4,
            critic_lr: 5e-5,
            gamma: 0.99,
            lambda: 0.95,
            clip: 0.1,
            entropy: 0.05,
            gate_prior: 0.0,
            gate_detach: false,
            entropy_on: EntropyOn::Fused,
            value: 0.5,
            epochs: 4,
            batch: 256,
            buffer: 512,
            max_grad_norm: 0.5,
            critic_max_grad_norm: None,
            kappa0: 1.0,
            log_kappa: false,
            critic_input: CriticInput::ClippedAoi,
            bootstrap_time_limit: false,
            select_best: false,
            validate_every: 50,
            validation_episodes: 4,
            fault_randomization: 0.0,
            train_layouts: 0,
            net: NetKind::Mlp,
            set_h1: default_set_h1(),
            set_embed: default_set_embed(),
            bptt_chunk: 10,
        }
    }

    /// The default profile: Table I where no learning defect was measured, and these departures
    /// (ARCHITECTURE.md lists the measurement behind each).
    pub fn default_profile() -> Self {
        Hyper {
            profile: Profile::Default,
            lr: 1.5e-4,
            gate_lr: 3e-4,
            critic_lr: 5e-4,
            entropy: 0.01,
            entropy_on: EntropyOn::Learned,
            critic_max_grad_norm: Some(10.0),
            kappa0: 8.0,
            log_kappa: true,
            critic_input: CriticInput::LogAoi,
            bootstrap_time_limit: true,
            select_best: true,
            gate_prior: 0.03,
            fault_randomization: 0.1,
            ..Self::paper()
        }
    }

    /// `base` with one field set from `KEY=VALUE` (the field names of the manifest's `hyper`;
    /// the value is read as JSON, else as a string). The profile name stays `base`'s: an
    /// overridden run is told apart by its `hyper` values and its checkpoint fingerprint.
    pub fn with_override(base: &Hyper, kv: &str) -> Result<Hyper> {
        let config = |m: String| Error::Config(m);
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| config("expected KEY=VALUE".into()))?;
        let mut json = serde_json::to_value(base)?;
        let obj = json
            .as_object_mut()
            .ok_or_else(|| config("not an object".into()))?;
        if k == "profile" || !obj.contains_key(k) {
            let known: Vec<&str> = obj
                .keys()
                .map(String::as_str)
                .filter(|k| *k != "profile")
                .collect();
            return Err(config(format!(
                "unknown key `{k}` (known: {})",
                known.join(", ")
            )));
        }
        let value = serde_json::from_str(v).unwrap_or_else(|_| serde_json::Value::String(v.into()));
        obj.insert(k.to_string(), value);
        let h: Hyper = serde_json::from_value(json).map_err(|e| config(format!("`{k}`: {e}")))?;
        h.check()?;
        Ok(h)
    }

    /// Checks that every value is usable: learning rates, clips and κ₀ positive and finite,
    /// γ and λ in [0, 1], coefficients non-negative, counts at least 1. The error names the
    /// field.
    pub fn check(&self) -> Result<()> {
        let positive = [
            ("lr", self.lr),
            ("gate_lr", self.gate_lr),
            ("critic_lr", self.critic_lr),
            ("clip", self.clip),
            ("max_grad_norm", self.max_grad_norm),
            ("kappa0", self.kappa0),
            (
                "critic_max_grad_norm",
                self.critic_max_grad_norm.unwrap_or(1.0),
            ),
        ];
        for (k, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::Config(format!(
                    "`{k}` = {v}: must be a positive number"
                )));
            }
        }
        if !(self.kappa0 as f32).is_finite() {
            return Err(Error::Config(format!(
                "`kappa0` = {}: beyond the f32 range",
                self.kappa0
            )));
        }
        for (k, v) in [
            ("gamma", self.gamma),
            ("lambda", self.lambda),
            ("fault_randomization", self.fault_randomization),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(Error::Config(format!("`{k}` = {v}: must be in [0, 1]")));
            }
        }
        for (k, v) in [
            ("entropy", self.entropy),
            ("value", self.value),
            ("gate_prior", self.gate_prior),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::Config(format!(
                    "`{k}` = {v}: must be a non-negative number"
                )));
            }
        }
        let counts = [
            ("epochs", self.epochs as u64),
            ("batch", self.batch as u64),
            ("buffer", self.buffer as u64),
            ("validate_every", self.validate_every),
            ("validation_episodes", self.validation_episodes),
            ("bptt_chunk", self.bptt_chunk as u64),
        ];
        for (k, v) in counts {
            if v == 0 {
                return Err(Error::Config(format!("`{k}` must be at least 1")));
            }
        }
        for (k, v, max) in [
            ("set_h1", self.set_h1, onboard::setnet::MAX_SET_HIDDEN),
            ("set_embed", self.set_embed, onboard::setnet::MAX_EMBED),
        ] {
            if !(1..=max).contains(&v) {
                return Err(Error::Config(format!(
                    "`{k}` = {v}: must be in 1..={max} (the onboard runtime's capacity)"
                )));
            }
        }
        Ok(())
    }

    /// The values of a profile.
    pub fn of(profile: Profile) -> Self {
        match profile {
            Profile::Paper => Self::paper(),
            Profile::Default => Self::default_profile(),
        }
    }

    /// The values of a profile for `method`: the paper profile is the same for every method;
    /// the default one carries each method's own knobs as chosen on validation episodes with
    /// the same budget for every method (`scripts/tune.sh`, `results/tuning/table.md`).
    pub fn for_method(profile: Profile, method: onboard::blob::Method) -> Self {
        use onboard::blob::Method;
        let base = Self::of(profile);
        if profile == Profile::Paper {
            return base;
        }
        match method {
            Method::MaHeadNet => Hyper {
                gate_prior: 0.01,
                gate_detach: true,
                ..base
            },
            Method::FixedGate => Hyper {
                kappa0: 4.0,
                lr: 3e-4,
                ..base
            },
            Method::Mappo => Hyper {
                lr: 3e-4,
                entropy: 0.03,
                ..base
            },
            Method::Happo => Hyper {
                entropy: 0.03,
                ..base
            },
            Method::LstmMappo => base,
        }
    }
}

impl Default for Hyper {
    fn default() -> Self {
        Self::default_profile()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use onboard::blob::Method;

    /// The default profile of each method is its tuning choice: the flags of
    /// `results/tuning/choice.json` (written by `scripts/tune_summary.py` from validation
    /// episodes only) applied to the shared default profile give `Hyper::for_method`.
    #[test]
    fn the_default_profile_per_method_is_the_tuning_choice() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../results/tuning/choice.json");
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        for m in Method::ALL {
            let flags = v[m.name()]["flags"]
                .as_str()
                .unwrap_or_else(|| panic!("{path}: no choice for {}", m.name()));
            let mut h = Hyper::default_profile();
            let mut it = flags.split_whitespace();
            while let Some(f) = it.next() {
                assert_eq!(f, "--hyper", "{}: only --hyper flags are knobs", m.name());
                h = Hyper::with_override(&h, it.next().unwrap()).unwrap();
            }
            assert_eq!(Hyper::for_method(Profile::Default, m), h, "{}", m.name());
            assert_eq!(Hyper::for_method(Profile::Paper, m), Hyper::paper());
        }
    }
}
