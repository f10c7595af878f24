//! The files a run writes and reads back through the same types: `manifest.json`
//! ([`Manifest`]), `metrics.csv` ([`MetricsRow`]), `validation.csv` ([`ValidationRow`]), and
//! the CSV helpers that keep exactly the rows of completed rounds on `--resume`.

use super::*;

/// What a finished run reports (`manifest.json`, read back by [`Manifest::read`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Scenario, every field.
    pub scenario: Scenario,
    /// Method.
    pub method: String,
    /// Run seed.
    pub seed: u64,
    /// Episodes.
    pub episodes: u64,
    /// Slots per episode.
    pub steps_per_episode: usize,
    /// Parallel environments.
    pub envs: usize,
    /// Hidden width.
    pub hidden: usize,
    /// Observation layout of the actors ([`ObsLayout::version`]); left out for layout 1, the
    /// paper's (manifests older than the field have it).
    #[serde(default = "layout_one", skip_serializing_if = "is_layout_one")]
    pub obs_layout: u16,
    /// [`TRAINER_VERSION`] of the trainer that made it.
    pub trainer_version: u32,
    /// Training profile (`paper` or `default`).
    pub profile: Profile,
    /// Every hyperparameter and protocol choice of the run.
    pub hyper: Hyper,
    /// κ of each exported actor [κ_sch, κ_tra, κ_int].
    pub kappa: Vec<[f32; 3]>,
    /// Which policy was exported, and why.
    pub selection: Selection,
    /// Git revision of the code that trained it.
    pub git_revision: String,
    /// Wall time of training (all sessions), s.
    #[serde(deserialize_with = "host_sim::run::nullable::f64")]
    pub training_time_s: f64,
    /// Environment steps per second of wall time.
    #[serde(deserialize_with = "host_sim::run::nullable::f64")]
    pub env_steps_per_s: f64,
    /// Greedy evaluation of the f32 path on held-out seeds.
    pub eval_f32: RunSummary,
    /// Sampled (stochastic) evaluation of the f32 path on the same seeds: what PPO optimised.
    pub eval_sampled: RunSummary,
    /// Rule-Only (the argmax of the masked priors) on the same seeds, for comparison.
    pub eval_rule_only: RunSummary,
    /// Greedy evaluation of the int8 path on the same seeds (none for LSTM-MAPPO).
    pub eval_int8: Option<RunSummary>,
    /// f32 vs int8 on rollout observations (none for LSTM-MAPPO).
    pub agreement: Option<Agreement>,
}

fn layout_one() -> u16 {
    1
}

fn is_layout_one(v: &u16) -> bool {
    *v == 1
}

impl Manifest {
    /// Reads a `manifest.json` back; a missing, renamed or mistyped field is an error naming
    /// the file and the field.
    pub fn read(path: &Path) -> Result<Manifest> {
        Self::parse(&std::fs::read(path).at(path)?).at(path)
    }

    /// Parses the bytes of a `manifest.json`.
    pub fn parse(bytes: &[u8]) -> serde_json::Result<Manifest> {
        serde_json::from_slice(bytes)
    }
}

/// Which policy of the run was exported.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Selection {
    /// `last` (the policy after the final update) or `best-validation` (the lowest mean greedy
    /// objective P1 on the validation episodes among the checkpoints validated, the initial
    /// policy included).
    pub rule: String,
    /// Training episodes behind the exported policy.
    pub episode: u64,
    /// Its mean greedy validation objective P1 (`None` when nothing was validated).
    pub validation_objective: Option<f64>,
    /// Rule-Only's mean objective P1 on the same validation episodes.
    pub rule_only_validation_objective: Option<f64>,
}

/// One greedy validation during training (a row of `validation.csv`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ValidationRow {
    /// Training episodes completed when the policy was validated.
    pub episode: u64,
    /// Mean greedy objective P1 over the validation episodes.
    pub objective: f64,
    /// Mean greedy return.
    pub ret: f64,
    /// Whether this policy became the best so far.
    pub best: bool,
}

impl ValidationRow {
    /// Reads `validation.csv` (header `episode,objective,return,best`) back into rows; a
    /// malformed line is an error naming the file, the line and the field.
    pub fn read_csv(path: &Path) -> Result<Vec<ValidationRow>> {
        let text = std::fs::read_to_string(path).at(path)?;
        let mut lines = text.lines();
        if lines.next() != Some(VALIDATION_HEADER.trim_end()) {
            return Err(Error::parse(path, "not a validation.csv header"));
        }
        lines
            .enumerate()
            .map(|(i, line)| {
                let bad = |f: &str| Error::parse(path, format!("line {}: field `{f}`", i + 2));
                let mut it = line.split(',');
                let mut next = |f: &str| it.next().ok_or_else(|| bad(f));
                let row = ValidationRow {
                    episode: next("episode")?.parse().map_err(|_| bad("episode"))?,
                    objective: next("objective")?.parse().map_err(|_| bad("objective"))?,
                    ret: next("return")?.parse().map_err(|_| bad("return"))?,
                    best: match next("best")? {
                        "1" => true,
                        "0" => false,
                        _ => return Err(bad("best")),
                    },
                };
                if it.next().is_some() || !row.objective.is_finite() || !row.ret.is_finite() {
                    return Err(bad("objective"));
                }
                Ok(row)
            })
            .collect()
    }

    pub(super) fn to_csv_line(self) -> String {
        format!(
            "{},{},{},{}\n",
            self.episode,
            self.objective,
            self.ret,
            u8::from(self.best)
        )
    }
}

/// One row of `metrics.csv`: one training episode.
#[derive(Debug, Clone, PartialEq)]
pub struct MetricsRow {
    /// Global episode index.
    pub episode: u64,
    /// Σ r_t.
    pub ret: f64,
    /// Mean LP AoI, s.
    pub aoi_lp: f64,
    /// Mean SP AoI, s.
    pub aoi_sp: f64,
    /// Objective P1.
    pub objective: f64,
    /// LP PSR (NaN when no LP was generated).
    pub psr_lp: f64,
    /// SP PSR.
    pub psr_sp: f64,
    /// Mean rule reliance 1 − ζ per UAV and head (sch, tra, int).
    pub reliance: Vec<[f64; 3]>,
    /// Collisions.
    pub collisions: u64,
    /// Boundary violations.
    pub boundary: u64,
    /// Whether the episode ended on energy.
    pub energy_violation: bool,
    /// Wall time of the run when the episode's round ended, s.
    pub wall_s: f64,
}

pub(super) const METRICS_FIELDS: [&str; 7] = [
    "episode",
    "return",
    "aoi_lp",
    "aoi_sp",
    "objective",
    "psr_lp",
    "psr_sp",
];
pub(super) const METRICS_TAIL: [&str; 4] = ["collisions", "boundary", "energy_violation", "wall_s"];
/// The three heads, in the order of every per-head column and array.
pub const HEADS: [&str; 3] = ["sch", "tra", "int"];

impl MetricsRow {
    /// The CSV header for `n_uav` UAVs (with its newline).
    pub fn header(n_uav: usize) -> String {
        let mut h: Vec<String> = METRICS_FIELDS.iter().map(|s| s.to_string()).collect();
        for u in 0..n_uav {
            h.extend(HEADS.map(|head| format!("reliance_u{u}_{head}")));
        }
        h.extend(METRICS_TAIL.iter().map(|s| s.to_string()));
        h.join(",") + "\n"
    }

    pub(super) fn from_finished(f: &Finished, wall_s: f64) -> Self {
        let s = &f.summary;
        MetricsRow {
            episode: s.episode,
            ret: s.ret,
            aoi_lp: s.aoi_lp,
            aoi_sp: s.aoi_sp,
            objective: s.objective,
            psr_lp: s.psr_lp,
            psr_sp: s.psr_sp,
            reliance: f.reliance.clone(),
            collisions: s.collisions,
            boundary: s.boundary,
            energy_violation: s.energy_violation,
            wall_s,
        }
    }

    /// The row as a CSV line (with its newline).
    pub fn to_csv_line(&self) -> String {
        let mut r = format!(
            "{},{},{},{},{},{},{}",
            self.episode,
            self.ret,
            self.aoi_lp,
            self.aoi_sp,
            self.objective,
            self.psr_lp,
            self.psr_sp
        );
        for u in &self.reliance {
            for v in u {
                r.push_str(&format!(",{v}"));
            }
        }
        r.push_str(&format!(
            ",{},{},{},{:.3}\n",
            self.collisions,
            self.boundary,
            u8::from(self.energy_violation),
            self.wall_s
        ));
        r
    }

    /// Reads `metrics.csv` back: the header must be the one [`MetricsRow::header`] writes for
    /// some number of UAVs, and every row must parse; otherwise an error names the file, the
    /// line and the field.
    pub fn read_csv(path: &Path) -> Result<Vec<MetricsRow>> {
        let at = |line: usize, f: &str| Error::parse(path, format!("line {line}: field `{f}`"));
        let text = std::fs::read_to_string(path).at(path)?;
        let mut lines = text.lines();
        let head = lines.next().unwrap_or_default();
        let cols = head.split(',').count();
        let n_uav = cols.saturating_sub(METRICS_FIELDS.len() + METRICS_TAIL.len()) / 3;
        if format!("{head}\n") != Self::header(n_uav) {
            return Err(Error::parse(path, "not a metrics.csv header"));
        }
        let names: Vec<&str> = head.split(',').collect();
        lines
            .enumerate()
            .map(|(i, line)| {
                let vals: Vec<&str> = line.split(',').collect();
                if vals.len() != cols {
                    return Err(at(i + 2, names.get(vals.len()).unwrap_or(&"(extra)")));
                }
                let num = |c: usize| -> Result<f64> {
                    vals[c].parse::<f64>().map_err(|_| at(i + 2, names[c]))
                };
                let int = |c: usize| -> Result<u64> {
                    vals[c].parse::<u64>().map_err(|_| at(i + 2, names[c]))
                };
                let r = 7 + 3 * n_uav;
                Ok(MetricsRow {
                    episode: int(0)?,
                    ret: num(1)?,
                    aoi_lp: num(2)?,
                    aoi_sp: num(3)?,
                    objective: num(4)?,
                    psr_lp: num(5)?,
                    psr_sp: num(6)?,
                    reliance: (0..n_uav)
                        .map(|u| Ok([num(7 + 3 * u)?, num(8 + 3 * u)?, num(9 + 3 * u)?]))
                        .collect::<Result<_>>()?,
                    collisions: int(r)?,
                    boundary: int(r + 1)?,
                    energy_violation: match vals[r + 2] {
                        "0" => false,
                        "1" => true,
                        _ => return Err(at(i + 2, names[r + 2])),
                    },
                    wall_s: num(r + 3)?,
                })
            })
            .collect()
    }
}

/// Keeps the rows of a CSV file (header `header`) whose first column, an episode count, passes
/// `keep`; rewrites the file with them.
pub(super) fn restart_csv(path: &Path, header: &str, keep: impl Fn(u64) -> bool) -> Result<()> {
    let mut text = String::from(header);
    if let Ok(old) = std::fs::read_to_string(path) {
        for line in old.lines().skip(1) {
            if line
                .split(',')
                .next()
                .and_then(|e| e.parse::<u64>().ok())
                .is_some_and(&keep)
            {
                text.push_str(line);
                text.push('\n');
            }
        }
    }
    std::fs::write(path, &text).at(path)
}

pub(super) fn append(path: &Path, text: &str) -> Result<()> {
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(path)
        .at(path)?;
    f.write_all(text.as_bytes()).at(path)
}

pub(super) const VALIDATION_HEADER: &str = "episode,objective,return,best\n";
