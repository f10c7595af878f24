//! `host-sim view --html`: one episode as a self-contained replay page. The page
//! (`assets/replay.html`, its script and style inline) gets the episode as JSON in a
//! `<script type="application/json">` element: no network, no server, no other file. It has a
//! timeline slider and play, the UAVs' positions and paths, their serving links, the GTs'
//! LP ages as colour, and the selected UAV's masks and, where the trace has decisions, its
//! priors, gates and fused logits.
//!
//! Positions are embedded exactly (JSON's shortest round-trip form, as the trace writes
//! them), so what the page shows at a slot equals the trace; logits and gates are rounded to
//! 10⁻⁴ to keep the page small.

use super::read::{Decision, Episode, Heads};
use serde::Serialize;
use std::io::Write;

/// The page, with `/*EPISODE*/` where the episode's JSON goes.
const TEMPLATE: &str = include_str!("assets/replay.html");
const SLOT_MARK: &str = "/*EPISODE*/";

#[derive(Serialize)]
struct Page<'a> {
    scenario: &'a str,
    episode: u64,
    area_m: f64,
    d_safe_m: f64,
    tau_s: f64,
    gts: Vec<PageGt<'a>>,
    slots: Vec<PageSlot>,
}

#[derive(Serialize)]
struct PageGt<'a> {
    x: f64,
    y: f64,
    kind: &'a str,
}

#[derive(Serialize)]
struct PageSlot {
    t: usize,
    objective: f64,
    /// LP AoI per GT (`None`: untracked).
    lp: Vec<Option<f64>>,
    uavs: Vec<PageUav>,
}

#[derive(Serialize)]
struct PageUav {
    x: f64,
    y: f64,
    gt: Option<usize>,
    mv: usize,
    energy_j: f64,
    sinr_db: Option<f64>,
    lost: bool,
    rule_prior: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    decision: Option<PageDecision>,
}

#[derive(Serialize)]
struct PageDecision {
    masks_sch: Vec<bool>,
    masks_tra: Vec<bool>,
    target: Option<usize>,
    priors: Heads3,
    learned: Option<Heads3>,
    gates: Option<[f32; 3]>,
    fused: Heads3,
    chosen: [usize; 3],
}

/// A head's values rounded to 10⁻⁴ (`None`: masked).
#[derive(Serialize)]
struct Heads3 {
    sch: Vec<Option<f32>>,
    tra: Vec<Option<f32>>,
    int: Vec<Option<f32>>,
}

fn round4(v: f32) -> Option<f32> {
    // Non-finite values (a masked −∞, should one appear) become `null` like masked entries.
    v.is_finite().then(|| (v * 1e4).round() / 1e4)
}

fn heads(h: &Heads<f32>) -> Heads3 {
    let r = |v: &[f32]| v.iter().map(|&x| round4(x)).collect();
    Heads3 {
        sch: r(&h.sch),
        tra: r(&h.tra),
        int: r(&h.int),
    }
}

fn fused(h: &Heads<Option<f32>>) -> Heads3 {
    let r = |v: &[Option<f32>]| v.iter().map(|x| x.and_then(round4)).collect();
    Heads3 {
        sch: r(&h.sch),
        tra: r(&h.tra),
        int: r(&h.int),
    }
}

fn decision(d: &Decision) -> PageDecision {
    PageDecision {
        masks_sch: d.masks.sch.clone(),
        masks_tra: d.masks.tra.clone(),
        target: d.target,
        priors: heads(&d.priors),
        learned: d.learned.as_ref().map(heads),
        gates: d.gates.map(|g| [g.sch, g.tra, g.int]),
        fused: fused(&d.fused),
        chosen: [d.chosen.sch, d.chosen.tra, d.chosen.int],
    }
}

/// The episode as the page's JSON.
fn page_json(ep: &Episode) -> serde_json::Result<String> {
    let page = Page {
        scenario: &ep.scenario,
        episode: ep.index,
        area_m: ep.area_m,
        d_safe_m: ep.d_safe_m,
        tau_s: ep.tau_s,
        gts: ep
            .gts
            .iter()
            .map(|g| PageGt {
                x: g.x,
                y: g.y,
                kind: &g.kind,
            })
            .collect(),
        slots: ep
            .slots
            .iter()
            .map(|s| PageSlot {
                t: s.t,
                objective: s.objective,
                lp: s.gts.iter().map(|g| g.aoi_lp).collect(),
                uavs: s
                    .uavs
                    .iter()
                    .map(|u| PageUav {
                        x: u.x,
                        y: u.y,
                        gt: u.gt,
                        mv: u.mv,
                        energy_j: u.energy_j,
                        sinr_db: u.sinr_db,
                        lost: u.lost,
                        rule_prior: u.rule_prior,
                        decision: u.decision.as_ref().map(decision),
                    })
                    .collect(),
            })
            .collect(),
    };
    // Inside a <script> element "</script" would end it early and "<!--" change how it is
    // parsed: every '<' (only ever inside a JSON string) becomes the JSON escape \u003c.
    Ok(serde_json::to_string(&page)?.replace('<', "\\u003c"))
}

/// Writes the replay page of `ep` to `out`.
pub fn write(ep: &Episode, out: &mut impl Write) -> Result<(), String> {
    let (head, tail) = TEMPLATE
        .split_once(SLOT_MARK)
        .ok_or("the page template has no episode mark")?;
    let json = page_json(ep).map_err(|e| e.to_string())?;
    out.write_all(head.as_bytes())
        .and_then(|()| out.write_all(json.as_bytes()))
        .and_then(|()| out.write_all(tail.as_bytes()))
        .map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_script_end_in_the_data_cannot_close_the_element() {
        let ep = Episode {
            index: 0,
            scenario: "<!--<script></script><b>".into(),
            tau_s: 1.0,
            area_m: 10.0,
            d_safe_m: 1.0,
            gts: Vec::new(),
            slots: Vec::new(),
        };
        let mut page = Vec::new();
        write(&ep, &mut page).unwrap();
        let page = String::from_utf8(page).unwrap();
        let data = page.split("id=\"episode\">").nth(1).unwrap();
        let data = data.split("</script>").next().unwrap();
        assert!(!data.contains('<'), "{data}");
        let back: serde_json::Value = serde_json::from_str(data).unwrap();
        assert_eq!(back["scenario"], "<!--<script></script><b>");
        assert_eq!(round4(1.234_56), Some(1.2346));
        assert_eq!(round4(f32::NEG_INFINITY), None);
    }
}
