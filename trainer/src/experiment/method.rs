//! The methods of SPEC §6 as the experiments name, label and colour them.

use crate::hyper::Hyper;
use crate::train::{identity_at, TRAINER_VERSION};
use onboard::blob::Method;
use onboard::obs::ObsLayout;

/// A method of SPEC §6.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MethodId {
    /// Trained by `trainer`.
    Learned(Method),
    /// A host-sim heuristic, by its policy name.
    Heuristic(&'static str),
    /// Trained by `trainer` at the fault point itself, faults included, reading observation
    /// layout 2 (neighbour presence and report age; robustness only; at a point without
    /// faults it is trained there without any).
    TrainedWithFaults(Method),
}

impl MethodId {
    /// Every method, in legend order (the index is its colour).
    pub const ALL: [MethodId; 9] = [
        MethodId::Learned(Method::MaHeadNet),
        MethodId::Learned(Method::Mappo),
        MethodId::Learned(Method::FixedGate),
        MethodId::Learned(Method::Happo),
        MethodId::Learned(Method::LstmMappo),
        MethodId::Heuristic("rule-only"),
        MethodId::Heuristic("aoi-sto-lite"),
        MethodId::Heuristic("aoi-hungarian"),
        MethodId::Heuristic("wi-lyap"),
    ];

    /// CLI and directory name.
    pub fn name(self) -> &'static str {
        match self {
            MethodId::Learned(m) => m.name(),
            MethodId::Heuristic(h) => h,
            MethodId::TrainedWithFaults(Method::MaHeadNet) => "ma-head-net-faults",
            MethodId::TrainedWithFaults(Method::Mappo) => "mappo-faults",
            MethodId::TrainedWithFaults(Method::FixedGate) => "fixed-gate-faults",
            MethodId::TrainedWithFaults(Method::Happo) => "happo-faults",
            MethodId::TrainedWithFaults(Method::LstmMappo) => "lstm-mappo-faults",
        }
    }

    /// The name the paper prints.
    pub fn label(self) -> &'static str {
        match self.name() {
            "ma-head-net" => "MA-HEAD-Net",
            "mappo" => "MAPPO",
            "fixed-gate" => "Fixed-Gate",
            "happo" => "HAPPO",
            "lstm-mappo" => "LSTM-MAPPO",
            "rule-only" => "Rule-Only",
            "aoi-sto-lite" => "AoI-STO-Lite",
            "aoi-hungarian" => "AoI-Hungarian",
            "wi-lyap" => "WI-Lyap",
            "ma-head-net-faults" => "MA-HEAD-Net (trained with faults)",
            other => other,
        }
    }

    /// Position in [`MethodId::ALL`] (the palette index; the fault-trained variant comes
    /// after them).
    pub fn index(self) -> usize {
        MethodId::ALL
            .iter()
            .position(|&m| m == self)
            .unwrap_or(MethodId::ALL.len())
    }

    /// Whether it is trained.
    pub fn is_learned(self) -> bool {
        self.learned_method().is_some()
    }

    /// The training method of a learned method.
    pub fn learned_method(self) -> Option<Method> {
        match self {
            MethodId::Learned(m) | MethodId::TrainedWithFaults(m) => Some(m),
            MethodId::Heuristic(_) => None,
        }
    }

    /// The observation layout its actors read: layout 3 for every learned method (a shared
    /// input, so the comparison stays fair; it has layout 2's neighbour presence and report
    /// age that the fault-trained variant needs); heuristics read views, not observations.
    pub fn obs_layout(self) -> ObsLayout {
        ObsLayout::V3
    }

    /// The trainer identity its results must carry ([`crate::train::trainer_identity`]);
    /// `None` for a heuristic.
    pub fn identity(self) -> Option<String> {
        self.identity_at(TRAINER_VERSION)
    }

    /// The identity trainer `version` gave its results.
    pub fn identity_at(self, version: u32) -> Option<String> {
        self.is_learned()
            .then(|| identity_at(version, &Hyper::default(), self.obs_layout()))
    }

    /// Parses a directory name.
    pub fn from_name(name: &str) -> Option<MethodId> {
        MethodId::ALL.into_iter().find(|m| m.name() == name)
    }
}
