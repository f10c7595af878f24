//! The methods of SPEC §6 as the experiments name, label and colour them.

use onboard::blob::Method;

/// A method of SPEC §6.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MethodId {
    /// Trained by `trainer`.
    Learned(Method),
    /// A host-sim heuristic, by its policy name.
    Heuristic(&'static str),
    /// Trained by `trainer` at the fault point itself, faults included (robustness only; at a
    /// point without faults it is the plain learned method).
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

    /// Parses a directory name.
    pub fn from_name(name: &str) -> Option<MethodId> {
        MethodId::ALL.into_iter().find(|m| m.name() == name)
    }
}
