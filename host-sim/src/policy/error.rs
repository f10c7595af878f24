//! Why a policy cannot be built or cannot fly a scenario.

use super::hil::HilError;
use crate::model::ModelError;

/// Why a policy cannot be built ([`super::by_name`]) or cannot fly a scenario
/// ([`super::Policy::check_scenario`]), or why it stopped ([`super::Policy::take_failure`]).
#[derive(Debug)]
pub enum PolicyError {
    /// A name [`super::by_name`] does not know.
    Unknown(String),
    /// A `hil:` name that is neither `hil:qemu:` nor `hil:serial:`.
    UnknownHilLink(String),
    /// A model file that cannot be read.
    ModelFile {
        /// The path given.
        path: String,
        /// Why it cannot be read.
        source: std::io::Error,
    },
    /// A model file that was read but cannot be used.
    Model {
        /// The path given.
        path: String,
        /// What is wrong with it.
        source: ModelError,
    },
    /// A model built for other dimensions than the scenario's.
    Shape(ShapeMismatch),
    /// A recurrent (LSTM-MAPPO) policy given to the feed-forward onboard path.
    Recurrent,
    /// The hardware-in-the-loop link.
    Hil(HilError),
    /// `--dump-views FILE` could not be written.
    DumpViews(std::io::Error),
}

/// Which of a model's dimensions differs from the scenario's.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ShapeMismatch {
    /// The model's K against the scenario's `num_gts`.
    Gts {
        /// The model's.
        model: usize,
        /// The scenario's.
        scenario: usize,
    },
    /// A GT-set model's K_max below the scenario's `num_gts`.
    GtsAbove {
        /// The model's K_max.
        k_max: usize,
        /// The scenario's.
        scenario: usize,
    },
    /// The model's U against the scenario's `num_uavs`.
    Uavs {
        /// The model's.
        model: usize,
        /// The scenario's.
        scenario: usize,
    },
    /// The model's 𝓛^int against the scenario's `intervals`.
    Intervals {
        /// The model's.
        model: Vec<u16>,
        /// The scenario's.
        scenario: Vec<u16>,
    },
}

impl std::fmt::Display for ShapeMismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ShapeMismatch::Gts { model, scenario } => {
                write!(
                    f,
                    "model is for K = {model}, scenario has num_gts = {scenario}"
                )
            }
            ShapeMismatch::GtsAbove { k_max, scenario } => {
                write!(
                    f,
                    "model serves up to K_max = {k_max} GTs, scenario has num_gts = {scenario}"
                )
            }
            ShapeMismatch::Uavs { model, scenario } => {
                write!(
                    f,
                    "model is for U = {model}, scenario has num_uavs = {scenario}"
                )
            }
            ShapeMismatch::Intervals { model, scenario } => write!(
                f,
                "model intervals {model:?} differ from scenario intervals {scenario:?}"
            ),
        }
    }
}

impl std::fmt::Display for PolicyError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PolicyError::Unknown(name) => write!(
                f,
                "unknown policy `{name}` (known: {}, adversarial, model:FILE.q8, model-f32:FILE.safetensors, hil:qemu:[MACHINE:]FIRMWARE.elf[@MODEL.q8], hil:serial:PORT[@BAUD][@MODEL.q8])",
                super::POLICY_NAMES.join(", ")
            ),
            PolicyError::UnknownHilLink(name) => write!(
                f,
                "unknown HIL link `{name}`: hil:qemu:[MACHINE:]FIRMWARE.elf[@MODEL.q8] or hil:serial:PORT[@BAUD][@MODEL.q8]"
            ),
            PolicyError::ModelFile { path, source } => write!(f, "model file {path}: {source}"),
            PolicyError::Model { path, source } => write!(f, "model file {path}: {source}"),
            PolicyError::Shape(m) => m.fmt(f),
            PolicyError::Recurrent => f.write_str(
                "an lstm-mappo policy is recurrent: it flies through `trainer`, not the feed-forward onboard path",
            ),
            PolicyError::Hil(e) => e.fmt(f),
            PolicyError::DumpViews(e) => write!(f, "--dump-views: {e}"),
        }
    }
}

// No `source`: each message already ends with its cause's, and a cause chain printed after
// it (the trainer's binary joins the chain) would repeat it.
impl std::error::Error for PolicyError {}

impl From<ShapeMismatch> for PolicyError {
    fn from(m: ShapeMismatch) -> Self {
        PolicyError::Shape(m)
    }
}

impl From<HilError> for PolicyError {
    fn from(e: HilError) -> Self {
        PolicyError::Hil(e)
    }
}
