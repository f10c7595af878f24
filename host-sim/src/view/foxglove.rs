//! `host-sim view --mcap`: one episode as an MCAP file (the `mcap` crate, JSON messages with
//! JSON schemas) for Foxglove. Message times are the slot's start, t·τ from the episode's
//! start. Topics:
//!
//! - `/scene` (`foxglove.SceneUpdate`, one per slot): GTs as spheres coloured by LP AoI (green
//!   fresh, red at the episode's oldest; cubes for sensors), UAVs as spheres with their id,
//!   each serving link as a line, in frame `map` (x east, y north, z up, metres; UAVs at 50 m).
//! - `/uav/<id>` (`foxglove.PoseInFrame`, one per UAV and slot): the UAV's true position.
//! - `/uav/<id>/state` (`host_sim.UavState`): position, energy, served GT, move, SINR, lost,
//!   rule prior, and the gates ζ where the trace has decisions: Foxglove's Plot panel draws
//!   any of them.
//! - `/aoi` (`host_sim.Aoi`, one per slot): the P1 term, mean and largest LP AoI and each GT's.
//!
//! The JSON schemas are written here for exactly the fields we send (Foxglove's own schema
//! files are not copied); the two `foxglove.*` messages follow its published field names.

use super::read::Episode;
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::{Seek, Write};

/// Height of the UAVs in the scene, m (the paper's H).
const UAV_Z: f64 = 50.0;

#[derive(Serialize)]
struct Time {
    sec: u64,
    nsec: u32,
}

#[derive(Serialize, Clone, Copy)]
struct Vec3 {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize)]
struct Quat {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

#[derive(Serialize)]
struct Pose {
    position: Vec3,
    orientation: Quat,
}

fn pose(x: f64, y: f64, z: f64) -> Pose {
    Pose {
        position: Vec3 { x, y, z },
        orientation: Quat {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        },
    }
}

#[derive(Serialize, Clone, Copy)]
struct Color {
    r: f64,
    g: f64,
    b: f64,
    a: f64,
}

#[derive(Serialize)]
struct Shape {
    pose: Pose,
    size: Vec3,
    color: Color,
}

#[derive(Serialize)]
struct Line {
    /// 0: a line strip.
    #[serde(rename = "type")]
    kind: u8,
    pose: Pose,
    thickness: f64,
    scale_invariant: bool,
    points: Vec<Vec3>,
    color: Color,
    colors: Vec<Color>,
    indices: Vec<u32>,
}

#[derive(Serialize)]
struct Text {
    pose: Pose,
    billboard: bool,
    font_size: f64,
    scale_invariant: bool,
    color: Color,
    text: String,
}

#[derive(Serialize)]
struct Entity {
    timestamp: Time,
    frame_id: &'static str,
    id: String,
    lifetime: Time,
    frame_locked: bool,
    metadata: Vec<()>,
    arrows: Vec<()>,
    cubes: Vec<Shape>,
    spheres: Vec<Shape>,
    cylinders: Vec<()>,
    lines: Vec<Line>,
    triangles: Vec<()>,
    texts: Vec<Text>,
    models: Vec<()>,
}

#[derive(Serialize)]
struct SceneUpdate {
    deletions: Vec<()>,
    entities: Vec<Entity>,
}

#[derive(Serialize)]
struct PoseInFrame {
    timestamp: Time,
    frame_id: &'static str,
    pose: Pose,
}

#[derive(Serialize)]
struct UavState {
    t: usize,
    x: f64,
    y: f64,
    energy_j: f64,
    /// −1: no GT (Foxglove plots numbers, not nulls).
    gt: i64,
    #[serde(rename = "move")]
    mv: usize,
    sinr_db: Option<f64>,
    lost: bool,
    rule_prior: bool,
    gates: Option<[f32; 3]>,
}

#[derive(Serialize)]
struct Aoi {
    t: usize,
    objective: f64,
    mean_lp: Option<f64>,
    max_lp: Option<f64>,
    lp: Vec<Option<f64>>,
}

/// The JSON schemas of the four message types (`assets/schemas/`).
const SCENE_SCHEMA: &str = include_str!("assets/schemas/foxglove.SceneUpdate.json");
const POSE_SCHEMA: &str = include_str!("assets/schemas/foxglove.PoseInFrame.json");
const STATE_SCHEMA: &str = include_str!("assets/schemas/host_sim.UavState.json");
const AOI_SCHEMA: &str = include_str!("assets/schemas/host_sim.Aoi.json");

fn time(t_s: f64) -> Time {
    let ns = (t_s.max(0.0) * 1e9).round() as u64;
    Time {
        sec: ns / 1_000_000_000,
        nsec: (ns % 1_000_000_000) as u32,
    }
}

fn heat(a: Option<f64>, oldest: f64) -> Color {
    match a {
        None => Color {
            r: 0.8,
            g: 0.8,
            b: 0.8,
            a: 1.0,
        },
        Some(a) => {
            let f = (a / oldest).clamp(0.0, 1.0);
            Color {
                r: (40.0 + 200.0 * f) / 255.0,
                g: (170.0 - 140.0 * f) / 255.0,
                b: 60.0 / 255.0,
                a: 1.0,
            }
        }
    }
}

fn palette(u: usize) -> Color {
    let c = super::style::PALETTE[u % super::style::PALETTE.len()];
    Color {
        r: f64::from(c.0) / 255.0,
        g: f64::from(c.1) / 255.0,
        b: f64::from(c.2) / 255.0,
        a: 1.0,
    }
}

fn entity(id: String, stamp: f64) -> Entity {
    Entity {
        timestamp: time(stamp),
        frame_id: "map",
        id,
        lifetime: Time { sec: 0, nsec: 0 },
        frame_locked: false,
        metadata: Vec::new(),
        arrows: Vec::new(),
        cubes: Vec::new(),
        spheres: Vec::new(),
        cylinders: Vec::new(),
        lines: Vec::new(),
        triangles: Vec::new(),
        texts: Vec::new(),
        models: Vec::new(),
    }
}

/// How many messages of each topic [`write()`] wrote.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct Counts(pub BTreeMap<String, u64>);

/// Writes `ep` as MCAP to `out`; returns the message count per topic.
pub fn write(ep: &Episode, out: impl Write + Seek) -> Result<Counts, String> {
    let err = |e: mcap::McapError| e.to_string();
    let mut w = mcap::WriteOptions::new()
        .compression(None)
        .profile("")
        .create(out)
        .map_err(err)?;
    let none = BTreeMap::new();
    let json = "jsonschema";
    let scene_s = w
        .add_schema("foxglove.SceneUpdate", json, SCENE_SCHEMA.as_bytes())
        .map_err(err)?;
    let pose_s = w
        .add_schema("foxglove.PoseInFrame", json, POSE_SCHEMA.as_bytes())
        .map_err(err)?;
    let state_s = w
        .add_schema("host_sim.UavState", json, STATE_SCHEMA.as_bytes())
        .map_err(err)?;
    let aoi_s = w
        .add_schema("host_sim.Aoi", json, AOI_SCHEMA.as_bytes())
        .map_err(err)?;
    let scene = w
        .add_channel(scene_s, "/scene", "json", &none)
        .map_err(err)?;
    let aoi = w.add_channel(aoi_s, "/aoi", "json", &none).map_err(err)?;
    let n_uav = ep.slots.first().map_or(0, |s| s.uavs.len());
    let mut poses = Vec::new();
    let mut states = Vec::new();
    for u in 0..n_uav {
        poses.push(
            w.add_channel(pose_s, &format!("/uav/{u}"), "json", &none)
                .map_err(err)?,
        );
        states.push(
            w.add_channel(state_s, &format!("/uav/{u}/state"), "json", &none)
                .map_err(err)?,
        );
    }
    let oldest = ep
        .slots
        .iter()
        .flat_map(|s| s.gts.iter().filter_map(|g| g.aoi_lp))
        .fold(1.0f64, f64::max);
    let mut counts = Counts::default();
    let mut seq = 0u32;
    let mut send = |w: &mut mcap::Writer<_>, channel: u16, topic: &str, t_s: f64, body: &[u8]| {
        let stamp = (t_s.max(0.0) * 1e9).round() as u64;
        seq = seq.wrapping_add(1);
        *counts.0.entry(topic.to_string()).or_insert(0) += 1;
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channel,
                sequence: seq,
                log_time: stamp,
                publish_time: stamp,
            },
            body,
        )
    };
    for s in &ep.slots {
        let t_s = (s.t.saturating_sub(1)) as f64 * ep.tau_s;
        let mut gts = entity("gts".into(), t_s);
        for (k, g) in ep.gts.iter().enumerate() {
            let shape = Shape {
                pose: pose(g.x, g.y, 0.0),
                size: Vec3 {
                    x: 16.0,
                    y: 16.0,
                    z: 16.0,
                },
                color: heat(s.gts.get(k).and_then(|a| a.aoi_lp), oldest),
            };
            if g.kind == "sensor" {
                gts.cubes.push(shape);
            } else {
                gts.spheres.push(shape);
            }
        }
        let mut uavs = entity("uavs".into(), t_s);
        for (u, a) in s.uavs.iter().enumerate() {
            let mut color = palette(u);
            if a.lost {
                color.a = 0.4;
            }
            uavs.spheres.push(Shape {
                pose: pose(a.x, a.y, UAV_Z),
                size: Vec3 {
                    x: 24.0,
                    y: 24.0,
                    z: 24.0,
                },
                color,
            });
            uavs.texts.push(Text {
                pose: pose(a.x, a.y, UAV_Z + 20.0),
                billboard: true,
                font_size: 14.0,
                scale_invariant: true,
                color: Color {
                    r: 0.0,
                    g: 0.0,
                    b: 0.0,
                    a: 1.0,
                },
                text: format!("UAV {u}{}", if a.lost { " (lost)" } else { "" }),
            });
            if let Some(g) = a.gt.and_then(|k| ep.gts.get(k)) {
                uavs.lines.push(Line {
                    kind: 0,
                    pose: pose(0.0, 0.0, 0.0),
                    thickness: 2.0,
                    scale_invariant: true,
                    points: vec![
                        Vec3 {
                            x: a.x,
                            y: a.y,
                            z: UAV_Z,
                        },
                        Vec3 {
                            x: g.x,
                            y: g.y,
                            z: 0.0,
                        },
                    ],
                    color,
                    colors: Vec::new(),
                    indices: Vec::new(),
                });
            }
        }
        let update = SceneUpdate {
            deletions: Vec::new(),
            entities: vec![gts, uavs],
        };
        send(&mut w, scene, "/scene", t_s, &to_json(&update)?).map_err(err)?;
        for (u, a) in s.uavs.iter().enumerate() {
            let p = PoseInFrame {
                timestamp: time(t_s),
                frame_id: "map",
                pose: pose(a.x, a.y, UAV_Z),
            };
            send(&mut w, poses[u], &format!("/uav/{u}"), t_s, &to_json(&p)?).map_err(err)?;
            let st = UavState {
                t: s.t,
                x: a.x,
                y: a.y,
                energy_j: a.energy_j,
                gt: a.gt.map_or(-1, |k| k as i64),
                mv: a.mv,
                sinr_db: a.sinr_db,
                lost: a.lost,
                rule_prior: a.rule_prior,
                gates: a
                    .decision
                    .as_ref()
                    .and_then(|d| d.gates)
                    .map(|g| [g.sch, g.tra, g.int]),
            };
            send(
                &mut w,
                states[u],
                &format!("/uav/{u}/state"),
                t_s,
                &to_json(&st)?,
            )
            .map_err(err)?;
        }
        let lp: Vec<Option<f64>> = s.gts.iter().map(|g| g.aoi_lp).collect();
        let tracked: Vec<f64> = lp.iter().flatten().copied().collect();
        let a = Aoi {
            t: s.t,
            objective: s.objective,
            mean_lp: (!tracked.is_empty())
                .then(|| tracked.iter().sum::<f64>() / tracked.len() as f64),
            max_lp: tracked.iter().copied().reduce(f64::max),
            lp,
        };
        send(&mut w, aoi, "/aoi", t_s, &to_json(&a)?).map_err(err)?;
    }
    w.finish().map_err(err)?;
    Ok(counts)
}

fn to_json<T: Serialize>(v: &T) -> Result<Vec<u8>, String> {
    serde_json::to_vec(v).map_err(|e| e.to_string())
}
