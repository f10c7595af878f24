//! Reading a trace (`--trace FILE`, `crate::trace`) back for `host-sim view`: one episode,
//! streamed line by line (the other episodes' slots are skipped after a glance at their
//! `episode` key), into typed records. Only the fields the views need are read (the
//! observation vector of a decision is skipped); unknown ones are ignored.

use serde::Deserialize;
use std::fmt;
use std::io::BufRead;

/// A GT of the header (or of an episode's `layout` line).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Gt {
    /// Index.
    pub id: usize,
    /// Position, m.
    pub x: f64,
    /// Position, m.
    pub y: f64,
    /// `people`, `responder` or `sensor`.
    #[serde(rename = "type")]
    pub kind: String,
}

#[derive(Debug, Clone, Deserialize)]
struct Scenario {
    name: String,
    area_m: f64,
    d_safe_m: f64,
    tau_s: f64,
}

#[derive(Debug, Clone, Deserialize)]
struct Header {
    kind: String,
    version: u32,
    scenario: Scenario,
    gts: Vec<Gt>,
}

/// One UAV in one slot: where it was at the slot's start and what it did.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Uav {
    /// Index.
    pub id: usize,
    /// True position at slot start, m.
    pub x: f64,
    /// True position at slot start, m.
    pub y: f64,
    /// The GT it served (`None`: none).
    pub gt: Option<usize>,
    /// Whether it has left the network (written with faults on).
    #[serde(default)]
    pub lost: bool,
    /// Whether the monitor's rule prior decided the slot (written with the monitor on).
    #[serde(default)]
    pub rule_prior: bool,
    /// Energy left at slot end, J.
    pub energy_j: f64,
    /// The trajectory action flown (0 hovers, 1–8 every 45° from +x).
    #[serde(rename = "move")]
    pub mv: usize,
    /// The checkpoint interval used, mini-slots.
    pub interval: u16,
    /// The SINR of its link, dB (`None`: it served no GT).
    pub sinr_db: Option<f64>,
    /// How the onboard runtime decided (written by `--trace-decisions`).
    #[serde(default)]
    pub decision: Option<Decision>,
}

/// The three heads' values: scheduling (K GTs, then "no GT"), trajectory (9 moves), interval.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Heads<T> {
    /// Scheduling.
    pub sch: Vec<T>,
    /// Trajectory.
    pub tra: Vec<T>,
    /// Checkpoint interval.
    pub int: Vec<T>,
}

/// The masks of a decision (true = allowed).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Masks {
    /// Scheduling: K GTs, then "no GT".
    pub sch: Vec<bool>,
    /// Trajectory: the 9 moves.
    pub tra: Vec<bool>,
}

/// The gates ζ of the three heads.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
pub struct Gates {
    /// Scheduling.
    pub sch: f32,
    /// Trajectory.
    pub tra: f32,
    /// Checkpoint interval.
    pub int: f32,
}

/// The chosen indices.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
pub struct Chosen {
    /// GT (K: none).
    pub sch: usize,
    /// Move.
    pub tra: usize,
    /// Interval index.
    pub int: usize,
}

/// One UAV's decision as the trace records it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Decision {
    /// The masks.
    pub masks: Masks,
    /// The rule prior's target GT k*.
    pub target: Option<usize>,
    /// Rule priors.
    pub priors: Heads<f32>,
    /// The network's logits (`None`: no network).
    pub learned: Option<Heads<f32>>,
    /// Gates ζ (`None`: no network).
    pub gates: Option<Gates>,
    /// Fused logits, masked entries `None` (scheduling and trajectory).
    pub fused: Heads<Option<f32>>,
    /// What was chosen.
    pub chosen: Chosen,
}

/// A GT's ages at a slot's end (`None`: the class is untracked there).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct GtAge {
    /// LP AoI, s.
    pub aoi_lp: Option<f64>,
    /// SP AoI, s.
    pub aoi_sp: Option<f64>,
}

/// One slot of the episode.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Slot {
    /// Slot number, from 1.
    pub t: usize,
    /// The P1 term of the slot.
    pub objective: f64,
    /// Every UAV, by id.
    pub uavs: Vec<Uav>,
    /// Every GT, by id.
    pub gts: Vec<GtAge>,
}

/// What `view` draws: one episode of a trace.
#[derive(Debug, Clone, PartialEq)]
pub struct Episode {
    /// The episode's index in the trace.
    pub index: u64,
    /// The scenario's name.
    pub scenario: String,
    /// Slot length τ, s.
    pub tau_s: f64,
    /// Side of the area, m.
    pub area_m: f64,
    /// d_safe, m.
    pub d_safe_m: f64,
    /// The episode's GTs (its `layout` line where there is one, else the header's).
    pub gts: Vec<Gt>,
    /// Its slots in order.
    pub slots: Vec<Slot>,
}

/// Why a file cannot be viewed.
#[derive(Debug)]
pub enum ReadError {
    /// The file could not be read.
    Io(std::io::Error),
    /// The first line is not a trace header.
    NotATrace(String),
    /// A line is not what the trace format says (a truncated last line among them).
    BadLine {
        /// Line number, from 1.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// The requested episode is not in the trace.
    NoEpisode {
        /// The episode asked for.
        wanted: u64,
        /// How many episodes the trace holds (complete or not).
        seen: u64,
    },
    /// The episode's slots stop before its `episode` line (the run was cut short).
    Truncated {
        /// The episode.
        episode: u64,
        /// Slots read.
        slots: usize,
    },
}

impl fmt::Display for ReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReadError::Io(e) => write!(f, "{e}"),
            ReadError::NotATrace(why) => write!(f, "not a host-sim trace: {why}"),
            ReadError::BadLine { line, reason } => write!(f, "line {line}: {reason}"),
            ReadError::NoEpisode { wanted, seen } => match seen {
                0 => write!(f, "episode {wanted} is not in the trace (it holds none)"),
                n => write!(f, "episode {wanted} is not in the trace (it holds 0 to {})", n - 1),
            },
            ReadError::Truncated { episode, slots } => write!(
                f,
                "episode {episode} is truncated: {slots} slot lines and no `episode` line (the run was cut short?)"
            ),
        }
    }
}

impl std::error::Error for ReadError {}

/// The two keys every line after the header has.
#[derive(Deserialize)]
struct Kind {
    kind: String,
    #[serde(default)]
    episode: Option<u64>,
}

#[derive(Deserialize)]
struct LayoutLine {
    gts: Vec<Gt>,
}

/// Reads episode `wanted` of the trace in `input`; `progress` is told the bytes read so far.
pub fn read_episode(
    input: impl BufRead,
    wanted: u64,
    mut progress: impl FnMut(u64),
) -> Result<Episode, ReadError> {
    let mut lines = input.lines();
    let mut bytes = 0u64;
    let first = match lines.next() {
        Some(l) => l.map_err(ReadError::Io)?,
        None => return Err(ReadError::NotATrace("the file is empty".into())),
    };
    bytes += first.len() as u64 + 1;
    let header: Header = serde_json::from_str(&first)
        .map_err(|e| ReadError::NotATrace(format!("line 1 is no trace header ({e})")))?;
    if header.kind != "header" {
        return Err(ReadError::NotATrace(format!(
            "line 1 is a `{}` line, not the header",
            header.kind
        )));
    }
    if header.version != crate::trace::TRACE_VERSION {
        return Err(ReadError::NotATrace(format!(
            "trace version {} (this host-sim reads {})",
            header.version,
            crate::trace::TRACE_VERSION
        )));
    }
    let mut ep = Episode {
        index: wanted,
        scenario: header.scenario.name,
        tau_s: header.scenario.tau_s,
        area_m: header.scenario.area_m,
        d_safe_m: header.scenario.d_safe_m,
        gts: header.gts,
        slots: Vec::new(),
    };
    let mut seen = 0u64;
    let mut done = false;
    for (i, line) in lines.enumerate() {
        let line = line.map_err(ReadError::Io)?;
        bytes += line.len() as u64 + 1;
        progress(bytes);
        let n = i + 2;
        let bad = |e: serde_json::Error| ReadError::BadLine {
            line: n,
            reason: format!("{e}"),
        };
        let k: Kind = serde_json::from_str(&line).map_err(bad)?;
        let Some(e) = k.episode else {
            return Err(ReadError::BadLine {
                line: n,
                reason: format!("a `{}` line without `episode`", k.kind),
            });
        };
        seen = seen.max(e + 1);
        if e != wanted {
            if e > wanted && done {
                break;
            }
            continue;
        }
        match k.kind.as_str() {
            "layout" => ep.gts = serde_json::from_str::<LayoutLine>(&line).map_err(bad)?.gts,
            "slot" => ep.slots.push(serde_json::from_str(&line).map_err(bad)?),
            "episode" => done = true,
            other => {
                return Err(ReadError::BadLine {
                    line: n,
                    reason: format!("unknown line kind `{other}`"),
                })
            }
        }
    }
    if seen <= wanted {
        return Err(ReadError::NoEpisode { wanted, seen });
    }
    if !done {
        return Err(ReadError::Truncated {
            episode: wanted,
            slots: ep.slots.len(),
        });
    }
    Ok(ep)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = r#"{"kind":"header","version":1,"scenario":{"name":"s","area_m":100.0,"d_safe_m":20.0,"tau_s":1.0},"gts":[{"id":0,"x":1.0,"y":2.0,"type":"people"}],"uavs":[{"id":0,"x":5.0,"y":5.0}]}"#;

    fn slot(e: u64, t: usize) -> String {
        format!(
            r#"{{"kind":"slot","episode":{e},"t":{t},"objective":0.5,"uavs":[{{"id":0,"x":{t}.0,"y":5.0,"gt":null,"move":1,"energy_j":9.0,"interval":0,"sinr_db":null}}],"gts":[{{"aoi_lp":1.0,"aoi_sp":null}}]}}"#
        )
    }

    #[test]
    fn one_episode_of_several_and_every_refusal() {
        let end = |e: u64| format!(r#"{{"kind":"episode","episode":{e},"objective":1.0}}"#);
        let text = [
            HEADER.to_string(),
            slot(0, 1),
            end(0),
            slot(1, 1),
            slot(1, 2),
            end(1),
        ]
        .join("\n");
        let ep = read_episode(text.as_bytes(), 1, |_| {}).unwrap();
        assert_eq!(ep.slots.len(), 2);
        assert_eq!(ep.slots[1].uavs[0].x, 2.0);
        assert_eq!((ep.area_m, ep.d_safe_m, ep.gts.len()), (100.0, 20.0, 1));
        let err = |t: &str, e: u64| {
            read_episode(t.as_bytes(), e, |_| {})
                .unwrap_err()
                .to_string()
        };
        assert!(err(&text, 2).contains("holds 0 to 1"), "{}", err(&text, 2));
        assert!(err("", 0).contains("empty"));
        assert!(err("hello", 0).contains("not a host-sim trace"));
        assert!(err(&slot(0, 1), 0).contains("not a host-sim trace"));
        // Cut in the middle of a line, and cut before the episode's last line.
        let cut = &text[..text.len() - 10];
        assert!(err(cut, 1).starts_with("line 6"), "{}", err(cut, 1));
        let short = [HEADER.to_string(), slot(0, 1)].join("\n");
        assert!(err(&short, 0).contains("truncated"), "{}", err(&short, 0));
    }
}
