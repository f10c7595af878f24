//! The JSON Lines trace (`--trace FILE`), a stable format users parse (SPEC §5).
//!
//! Line kinds, in order: one `header`, then per episode (with a random layout, first its
//! `layout` line) its `slot` lines and one `episode` line. Version 1; key names exactly as
//! SPEC §5 writes them.

use crate::policy::DecisionDetails;
use crate::scenario::{Layout, Scenario};
use crate::sim::{layout, start_positions, SlotReport};
use crate::summary::EpisodeSummary;
use crate::traffic::GtType;
use serde::Serialize;
use std::io::{self, Write};

/// Trace format version written in the header.
pub const TRACE_VERSION: u32 = 1;

#[derive(Serialize)]
struct GtHeader {
    id: usize,
    x: f64,
    y: f64,
    #[serde(rename = "type")]
    kind: &'static str,
}

#[derive(Serialize)]
struct LayoutLine {
    kind: &'static str,
    episode: u64,
    gts: Vec<GtHeader>,
}

fn gt_lines(gts: &[(f64, f64, GtType)]) -> Vec<GtHeader> {
    gts.iter()
        .enumerate()
        .map(|(id, &(x, y, t))| GtHeader {
            id,
            x,
            y,
            kind: t.as_str(),
        })
        .collect()
}

#[derive(Serialize)]
struct UavHeader {
    id: usize,
    x: f64,
    y: f64,
}

#[derive(Serialize)]
struct Header<'a> {
    kind: &'static str,
    version: u32,
    scenario: &'a Scenario,
    gts: Vec<GtHeader>,
    uavs: Vec<UavHeader>,
}

#[derive(Serialize)]
struct Classes {
    lp: u32,
    sp: u32,
}

#[derive(Serialize)]
struct UavLine<'a> {
    id: usize,
    x: f64,
    y: f64,
    energy_j: f64,
    #[serde(rename = "move")]
    mv: usize,
    speed: f64,
    gt: Option<usize>,
    interval: u16,
    sinr_db: Option<f64>,
    lp_bits: f64,
    sp_served: &'a [usize],
    /// With faults on: where the UAV believed it was at slot start (x, y), and whether it has
    /// left the network.
    #[serde(skip_serializing_if = "Option::is_none")]
    believed: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    lost: Option<bool>,
    /// With the liveness monitor on: whether its rule prior decided this slot.
    #[serde(skip_serializing_if = "Option::is_none")]
    rule_prior: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    decision: Option<DecisionLine<'a>>,
}

#[derive(Serialize)]
struct HeadsLine<'a, T> {
    sch: &'a [T],
    tra: &'a [T],
    int: &'a [T],
}

/// Fused logits with masked entries as `null` (SPEC §5): a reader tells masked from allowed
/// without the masks.
#[derive(Serialize)]
struct FusedLine<'a> {
    sch: Vec<Option<f32>>,
    tra: Vec<Option<f32>>,
    int: &'a [f32],
}

fn unmasked(values: &[f32], mask: &[bool]) -> Vec<Option<f32>> {
    values
        .iter()
        .zip(mask)
        .map(|(&v, &ok)| ok.then_some(v))
        .collect()
}

#[derive(Serialize)]
struct GatesLine {
    sch: f32,
    tra: f32,
    int: f32,
}

#[derive(Serialize)]
struct ChosenLine {
    sch: usize,
    tra: usize,
    int: usize,
}

#[derive(Serialize)]
struct MasksLine<'a> {
    sch: &'a [bool],
    tra: &'a [bool],
}

#[derive(Serialize)]
struct DecisionLine<'a> {
    obs: &'a [f32],
    masks: MasksLine<'a>,
    target: Option<usize>,
    priors: HeadsLine<'a, f32>,
    learned: Option<HeadsLine<'a, f32>>,
    gates: Option<GatesLine>,
    fused: FusedLine<'a>,
    chosen: ChosenLine,
}

impl<'a> DecisionLine<'a> {
    fn new(d: &'a DecisionDetails) -> Self {
        let heads = |h: &'a crate::policy::Heads| HeadsLine {
            sch: &h.sch,
            tra: &h.tra,
            int: &h.int,
        };
        DecisionLine {
            obs: &d.obs,
            masks: MasksLine {
                sch: &d.masks_sch,
                tra: &d.masks_tra,
            },
            target: d.target,
            priors: heads(&d.priors),
            learned: d.learned.as_ref().map(heads),
            gates: d.gates.map(|g| GatesLine {
                sch: g[0],
                tra: g[1],
                int: g[2],
            }),
            fused: FusedLine {
                sch: unmasked(&d.fused.sch, &d.masks_sch),
                tra: unmasked(&d.fused.tra, &d.masks_tra),
                int: &d.fused.int,
            },
            chosen: ChosenLine {
                sch: d.chosen[0],
                tra: d.chosen[1],
                int: d.chosen[2],
            },
        }
    }
}

#[derive(Serialize)]
struct GtLine {
    aoi_lp: Option<f64>,
    aoi_sp: Option<f64>,
    q_lp: usize,
    q_sp: usize,
    high: bool,
}

#[derive(Serialize)]
struct SlotLine<'a> {
    kind: &'static str,
    episode: u64,
    t: usize,
    reward: f64,
    objective: f64,
    delivered: Classes,
    generated: Classes,
    uavs: Vec<UavLine<'a>>,
    gts: Vec<GtLine>,
    /// With faults on: the slot's fault events.
    #[serde(skip_serializing_if = "Option::is_none")]
    faults: Option<FaultsLine<'a>>,
}

#[derive(Serialize)]
struct FaultsLine<'a> {
    lost: &'a [usize],
    missed_reports: u32,
}

#[derive(Serialize)]
struct EpisodeLine {
    kind: &'static str,
    episode: u64,
    #[serde(rename = "return")]
    ret: f64,
    aoi_lp: f64,
    aoi_sp: f64,
    objective: f64,
    psr_lp: f64,
    psr_sp: f64,
    collisions: u64,
    boundary: u64,
    energy_violation: bool,
}

/// Writes a trace to any writer.
pub struct TraceWriter {
    out: Box<dyn Write>,
    decisions: bool,
    /// Whether the scenario has faults on (their fields are written only then).
    faults: bool,
}

impl TraceWriter {
    /// Starts a trace of `scenario`, writing its header line.
    pub fn new(out: Box<dyn Write>, scenario: &Scenario) -> io::Result<Self> {
        let mut w = TraceWriter {
            out,
            decisions: false,
            faults: !scenario.faults.is_off(),
        };
        // A random layout is each episode's own: its `layout` line, not the header, has it.
        let gts = match scenario.layout {
            Layout::Fixed => gt_lines(&layout(scenario)),
            Layout::Random => Vec::new(),
        };
        let header = Header {
            kind: "header",
            version: TRACE_VERSION,
            scenario,
            gts,
            uavs: start_positions(scenario)
                .into_iter()
                .enumerate()
                .map(|(id, (x, y))| UavHeader { id, x, y })
                .collect(),
        };
        w.line(&header)?;
        Ok(w)
    }

    /// The GT layout of episode `episode` (scenarios with [`Layout::Random`] only, before the
    /// episode's first slot): `{"kind":"layout","episode","gts":[…]}`, the header's GT format.
    pub fn layout(&mut self, episode: u64, gts: &[(f64, f64, GtType)]) -> io::Result<()> {
        self.line(&LayoutLine {
            kind: "layout",
            episode,
            gts: gt_lines(gts),
        })
    }

    /// Also write each UAV's `decision` object (`--trace-decisions`).
    pub fn with_decisions(mut self, on: bool) -> Self {
        self.decisions = on;
        self
    }

    /// Whether decision objects are written.
    pub fn decisions(&self) -> bool {
        self.decisions
    }

    fn line(&mut self, v: &impl Serialize) -> io::Result<()> {
        serde_json::to_writer(&mut self.out, v).map_err(io::Error::other)?;
        self.out.write_all(b"\n")
    }

    /// Writes one slot (the report must carry details); `decisions[u]`, when given, adds the
    /// `decision` object of UAV u (`--trace-decisions`); `rule_prior[u]`, when given (the
    /// liveness monitor is on), UAV u's `rule_prior`: whether the monitor's rule prior decided
    /// its slot.
    pub fn slot(
        &mut self,
        episode: u64,
        r: &SlotReport,
        decisions: &[Option<&DecisionDetails>],
        rule_prior: &[Option<bool>],
    ) -> io::Result<()> {
        let line = SlotLine {
            kind: "slot",
            episode,
            t: r.t,
            reward: r.reward,
            objective: r.objective,
            delivered: Classes {
                lp: r.delivered[0],
                sp: r.delivered[1],
            },
            generated: Classes {
                lp: r.generated[0],
                sp: r.generated[1],
            },
            uavs: r
                .uavs
                .iter()
                .enumerate()
                .map(|(id, u)| UavLine {
                    id,
                    x: u.x,
                    y: u.y,
                    energy_j: u.energy_j,
                    mv: u.mv,
                    speed: u.speed,
                    gt: u.gt,
                    interval: u.interval,
                    sinr_db: u.sinr_db,
                    lp_bits: u.lp_bits,
                    sp_served: &u.sp_served,
                    believed: self.faults.then_some([u.believed.0, u.believed.1]),
                    lost: self.faults.then_some(u.lost),
                    rule_prior: rule_prior.get(id).copied().flatten(),
                    decision: decisions.get(id).copied().flatten().map(DecisionLine::new),
                })
                .collect(),
            gts: r
                .gts
                .iter()
                .map(|g| GtLine {
                    aoi_lp: g.aoi_lp,
                    aoi_sp: g.aoi_sp,
                    q_lp: g.q_lp,
                    q_sp: g.q_sp,
                    high: g.high,
                })
                .collect(),
            faults: self.faults.then_some(FaultsLine {
                lost: &r.faults.lost,
                missed_reports: r.faults.missed_reports,
            }),
        };
        self.line(&line)
    }

    /// Writes the closing line of an episode.
    pub fn episode(&mut self, s: &EpisodeSummary) -> io::Result<()> {
        self.line(&EpisodeLine {
            kind: "episode",
            episode: s.episode,
            ret: s.ret,
            aoi_lp: s.aoi_lp,
            aoi_sp: s.aoi_sp,
            objective: s.objective,
            psr_lp: s.psr_lp,
            psr_sp: s.psr_sp,
            collisions: s.collisions,
            boundary: s.boundary,
            energy_violation: s.energy_violation,
        })
    }

    /// Flushes the writer.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }
}
