//! Float policies (one actor per UAV, or one shared) and their safetensors file.
//!
//! Tensor names (row-major f32, shapes [out, in]) for actor `a` ∈ 0…n_actors−1:
//!
//! | name | shape |
//! | --- | --- |
//! | `actor{a}.l1.weight`, `actor{a}.l1.bias` | `[H, D]`, `[H]` |
//! | `actor{a}.l2.weight`, `actor{a}.l2.bias` | `[H, H]`, `[H]` |
//! | `actor{a}.head_sch.weight`, `.bias` | `[K+1, H]`, `[K+1]` |
//! | `actor{a}.head_tra.weight`, `.bias` | `[9, H]`, `[9]` |
//! | `actor{a}.head_int.weight`, `.bias` | `[n_int, H]`, `[n_int]` (n_int = \|𝓛^int\|) |
//! | `actor{a}.gate.weight`, `.bias` | `[3, H]`, `[3]` (rows: sch, tra, int) |
//! | `actor{a}.kappa` | `[3]` (κ_sch, κ_tra, κ_int) |
//!
//! Header metadata (all strings): `format` = `ma-head-net-policy`, `format_version` = `1`,
//! `method`, `obs_layout`, `n_uav`, `n_gt`, `hidden`, `intervals` (comma-separated mini-slots),
//! `n_actors`, `scenario`. Python reads it with `safetensors.numpy.load_file` alone.
//!
//! A GT-set network (issue 42, [`onboard::setnet`]) is `format_version` = `2` with `net` =
//! `set`, `n_gt` = K_max, `hidden` = the context width C, and `h1`, `embed` (H₁, E); its
//! tensors per actor (G = 3 + 4(U − 1) global inputs):
//!
//! | name | shape |
//! | --- | --- |
//! | `actor{a}.enc1.weight`, `.bias` | `[H₁, 8]`, `[H₁]` |
//! | `actor{a}.enc2.weight`, `.bias` | `[E, H₁]`, `[E]` |
//! | `actor{a}.context.weight`, `.bias` | `[C, 2E + G]`, `[C]` |
//! | `actor{a}.query.weight`, `.bias` | `[E, C]`, `[E]` |
//! | `actor{a}.head_no_gt.weight`, `.bias` | `[1, C]`, `[1]` |
//! | `actor{a}.head_tra.weight`, `.bias` | `[9, C]`, `[9]` |
//! | `actor{a}.head_int.weight`, `.bias` | `[n_int, C]`, `[n_int]` |
//! | `actor{a}.gate.weight`, `.bias` | `[3, C]`, `[3]` |
//! | `actor{a}.kappa` | `[3]` |

use onboard::blob::Method;
use onboard::mlp::{check_dims, Dims, F32Actor, Network};
use onboard::obs::ObsLayout;
use onboard::setnet::{check_set_dims, F32SetActor, SetDims, SET_GT_INPUTS};
use safetensors::tensor::{Dtype, TensorView};
use std::collections::HashMap;

/// Float weights of one actor, rows `[out][in]`; the head layer concatenates sch | tra | int |
/// gate rows (the layout of [`onboard::mlp`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FloatActor {
    /// W1 `[H·D]`.
    pub w1: Vec<f32>,
    /// b1 `[H]`.
    pub b1: Vec<f32>,
    /// W2 `[H·H]`.
    pub w2: Vec<f32>,
    /// b2 `[H]`.
    pub b2: Vec<f32>,
    /// W3 `[O·H]`.
    pub w3: Vec<f32>,
    /// b3 `[O]`.
    pub b3: Vec<f32>,
    /// κ.
    pub kappa: [f32; 3],
}

/// Float weights of one GT-set actor ([`onboard::setnet`]): its five layers row-major
/// `[out][in]` with their biases, in the order of [`SetDims::lengths`] (encoder 1, encoder 2,
/// context, query, head, whose last three rows are the gates), and κ.
#[derive(Debug, Clone, PartialEq)]
pub struct FloatSetActor {
    /// The five layers (weights, bias).
    pub layers: [(Vec<f32>, Vec<f32>); 5],
    /// κ.
    pub kappa: [f32; 3],
}

/// The GT-set form of a policy: the encoder's widths and the actors.
#[derive(Debug, Clone, PartialEq)]
pub struct FloatSetNet {
    /// Encoder hidden width H₁.
    pub h1: usize,
    /// Embedding width E.
    pub embed: usize,
    /// One per UAV, or one shared.
    pub actors: Vec<FloatSetActor>,
}

/// A set of float actors with their shape and provenance.
#[derive(Debug, Clone, PartialEq)]
pub struct FloatPolicy {
    /// Shape of every actor (for a GT-set network, at K = K_max with `hidden` the context
    /// width).
    pub dims: Dims,
    /// Training method.
    pub method: Method,
    /// 𝓛^int, mini-slots.
    pub intervals: Vec<u16>,
    /// Scenario name it was built for.
    pub scenario: String,
    /// The MLP actors, one per UAV or one shared (empty for a GT-set network).
    pub actors: Vec<FloatActor>,
    /// The GT-set network instead of the MLP (issue 42), `None` for the paper's MLP.
    pub set: Option<FloatSetNet>,
}

/// The f32 network of one actor of a [`FloatPolicy`]: the paper's MLP or a GT-set actor.
#[derive(Debug, Clone, Copy)]
pub enum AnyF32Actor<'a> {
    /// The paper's MLP.
    Mlp(F32Actor<'a>),
    /// A GT-set actor.
    Set(F32SetActor<'a>),
}

impl Network for AnyF32Actor<'_> {
    fn dims(&self) -> Dims {
        match self {
            AnyF32Actor::Mlp(a) => a.dims(),
            AnyF32Actor::Set(a) => a.dims(),
        }
    }
    fn dims_for(&self, n_gt: usize) -> Option<Dims> {
        match self {
            AnyF32Actor::Mlp(a) => a.dims_for(n_gt),
            AnyF32Actor::Set(a) => a.dims_for(n_gt),
        }
    }
    fn kappa(&self) -> [f32; 3] {
        match self {
            AnyF32Actor::Mlp(a) => a.kappa(),
            AnyF32Actor::Set(a) => a.kappa(),
        }
    }
    fn uses_priors(&self) -> bool {
        match self {
            AnyF32Actor::Mlp(a) => a.uses_priors(),
            AnyF32Actor::Set(a) => a.uses_priors(),
        }
    }
    fn forward(&self, obs: &[f32], out: &mut [f32; onboard::MAX_OUT]) {
        match self {
            AnyF32Actor::Mlp(a) => a.forward(obs, out),
            AnyF32Actor::Set(a) => a.forward(obs, out),
        }
    }
}

/// A model file that cannot be used.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelError {
    /// An int8 blob that `onboard` refuses.
    Blob(onboard::blob::BlobError),
    /// Not a safetensors file (the safetensors crate's reason).
    NotSafetensors(String),
    /// A metadata entry that is missing or malformed: its key, and what is wrong with it.
    Metadata {
        /// The metadata key.
        key: &'static str,
        /// What is wrong, as the sentence's end ("missing", "is not a number", ...).
        problem: &'static str,
    },
    /// A tensor that is not in the file.
    TensorMissing(String),
    /// A tensor of another dtype or shape than the metadata make it.
    TensorShape {
        /// Its name.
        name: String,
        /// The shape the metadata give (F32).
        want: Vec<usize>,
        /// The dtype in the file.
        dtype: Dtype,
        /// The shape in the file.
        shape: Vec<usize>,
    },
    /// Dimensions the runtime cannot hold.
    Dims(onboard::mlp::ShapeError),
    /// The interval set's size differs from the dimensions' n_int.
    IntervalCount,
    /// A weight that is not finite.
    NotFinite,
}

impl std::fmt::Display for ModelError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ModelError::Blob(e) => e.fmt(f),
            ModelError::NotSafetensors(e) => write!(f, "not a safetensors file: {e}"),
            ModelError::Metadata { key, problem } => write!(f, "metadata `{key}` {problem}"),
            ModelError::TensorMissing(name) => write!(f, "tensor `{name}` missing"),
            ModelError::TensorShape {
                name,
                want,
                dtype,
                shape,
            } => write!(
                f,
                "tensor `{name}`: want F32 {want:?}, got {dtype:?} {shape:?}"
            ),
            ModelError::Dims(e) => e.fmt(f),
            ModelError::IntervalCount => f.write_str("interval set size differs from dims.n_int"),
            ModelError::NotFinite => f.write_str("a weight is not finite"),
        }
    }
}

impl std::error::Error for ModelError {}

impl From<onboard::blob::BlobError> for ModelError {
    fn from(e: onboard::blob::BlobError) -> Self {
        ModelError::Blob(e)
    }
}

impl From<onboard::mlp::ShapeError> for ModelError {
    fn from(e: onboard::mlp::ShapeError) -> Self {
        ModelError::Dims(e)
    }
}

fn meta_err(key: &'static str, problem: &'static str) -> ModelError {
    ModelError::Metadata { key, problem }
}

/// Rewrites a safetensors file with its JSON header keys sorted (the crate writes metadata in
/// hash-map order, which differs between runs), so that equal policies give equal bytes.
fn canonical_header(bytes: &[u8]) -> Vec<u8> {
    let n = u64::from_le_bytes(bytes[..8].try_into().expect("8-byte length")) as usize;
    let header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + n]).expect("valid header");
    // serde_json's map is a BTreeMap here: keys come out sorted.
    let mut text = serde_json::to_string(&header).expect("serializes");
    while !text.len().is_multiple_of(8) {
        text.push(' ');
    }
    let mut out = Vec::with_capacity(bytes.len());
    out.extend((text.len() as u64).to_le_bytes());
    out.extend(text.as_bytes());
    out.extend(&bytes[8 + n..]);
    out
}

impl FloatPolicy {
    /// The f32 network of the actor that flies UAV `uav` (shared actor 0 if there is one).
    pub fn actor(&self, uav: usize) -> AnyF32Actor<'_> {
        let pick = |n: usize| if n > uav { uav } else { 0 };
        if let Some(set) = &self.set {
            let a = &set.actors[pick(set.actors.len())];
            let layers = core::array::from_fn(|i| (&a.layers[i].0[..], &a.layers[i].1[..]));
            return AnyF32Actor::Set(
                F32SetActor::new(
                    self.set_dims().expect("a set policy has set dims"),
                    layers,
                    a.kappa,
                    self.method.uses_priors(),
                )
                .expect("FloatPolicy keeps its shapes consistent"),
            );
        }
        let a = &self.actors[pick(self.actors.len())];
        AnyF32Actor::Mlp(
            F32Actor::new(
                self.dims,
                [(&a.w1, &a.b1), (&a.w2, &a.b2), (&a.w3, &a.b3)],
                a.kappa,
                self.method.uses_priors(),
            )
            .expect("FloatPolicy keeps its shapes consistent"),
        )
    }

    /// The set shape of a GT-set policy (`None` for the MLP).
    pub fn set_dims(&self) -> Option<SetDims> {
        self.set.as_ref().map(|s| SetDims {
            base: self.dims,
            h1: s.h1,
            embed: s.embed,
        })
    }

    /// The number of actors (one per UAV, or one shared).
    pub fn n_actors(&self) -> usize {
        self.set
            .as_ref()
            .map_or(self.actors.len(), |s| s.actors.len())
    }

    /// κ of every actor.
    pub fn kappas(&self) -> Vec<[f32; 3]> {
        match &self.set {
            Some(s) => s.actors.iter().map(|a| a.kappa).collect(),
            None => self.actors.iter().map(|a| a.kappa).collect(),
        }
    }

    /// Serializes to safetensors bytes (tensor names and metadata in the module docs).
    pub fn to_safetensors(&self) -> Vec<u8> {
        let d = self.dims;
        let h = d.hidden;
        let mut tensors: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
        let bytes = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        if let (Some(set), Some(sd)) = (&self.set, self.set_dims()) {
            for (i, a) in set.actors.iter().enumerate() {
                for (name, shape, data) in set_tensors(&sd, a) {
                    tensors.push((format!("actor{i}.{name}"), shape, bytes(data)));
                }
            }
        }
        for (i, a) in self.actors.iter().enumerate() {
            let p = format!("actor{i}");
            tensors.push((format!("{p}.l1.weight"), vec![h, d.obs()], bytes(&a.w1)));
            tensors.push((format!("{p}.l1.bias"), vec![h], bytes(&a.b1)));
            tensors.push((format!("{p}.l2.weight"), vec![h, h], bytes(&a.w2)));
            tensors.push((format!("{p}.l2.bias"), vec![h], bytes(&a.b2)));
            let heads = [
                ("head_sch", 0, d.n_sch()),
                ("head_tra", d.tra_offset(), onboard::N_MOVES),
                ("head_int", d.int_offset(), d.n_int),
                ("gate", d.gate_offset(), 3),
            ];
            for (name, off, n) in heads {
                tensors.push((
                    format!("{p}.{name}.weight"),
                    vec![n, h],
                    bytes(&a.w3[off * h..(off + n) * h]),
                ));
                tensors.push((
                    format!("{p}.{name}.bias"),
                    vec![n],
                    bytes(&a.b3[off..off + n]),
                ));
            }
            tensors.push((format!("{p}.kappa"), vec![3], bytes(&a.kappa)));
        }
        let views: Vec<(String, TensorView<'_>)> = tensors
            .iter()
            .map(|(n, s, b)| {
                (
                    n.clone(),
                    TensorView::new(Dtype::F32, s.clone(), b).expect("sizes match"),
                )
            })
            .collect();
        let intervals: Vec<String> = self.intervals.iter().map(|v| v.to_string()).collect();
        let mut meta: Vec<(&str, String)> = vec![
            ("format", "ma-head-net-policy".to_string()),
            (
                "format_version",
                if self.set.is_some() { "2" } else { "1" }.to_string(),
            ),
            ("method", self.method.name().to_string()),
            ("obs_layout", d.layout.version().to_string()),
            ("n_uav", d.n_uav.to_string()),
            ("n_gt", d.n_gt.to_string()),
            ("hidden", d.hidden.to_string()),
            ("intervals", intervals.join(",")),
            ("n_actors", self.n_actors().to_string()),
            ("scenario", self.scenario.clone()),
        ];
        if let Some(set) = &self.set {
            meta.push(("net", "set".to_string()));
            meta.push(("h1", set.h1.to_string()));
            meta.push(("embed", set.embed.to_string()));
        }
        let meta: HashMap<String, String> =
            meta.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
        let bytes = safetensors::serialize(views, Some(meta)).expect("tensors are consistent");
        canonical_header(&bytes)
    }

    /// Reads a policy from safetensors bytes, checking every name, shape and dtype.
    pub fn from_safetensors(bytes: &[u8]) -> Result<Self, ModelError> {
        let st = safetensors::SafeTensors::deserialize(bytes)
            .map_err(|e| ModelError::NotSafetensors(e.to_string()))?;
        let (_, meta) = safetensors::SafeTensors::read_metadata(bytes)
            .map_err(|e| ModelError::NotSafetensors(e.to_string()))?;
        let meta = meta.metadata().clone().unwrap_or_default();
        let get = |k: &'static str| meta.get(k).ok_or_else(|| meta_err(k, "missing"));
        let num = |k: &'static str| -> Result<usize, ModelError> {
            get(k)?.parse().map_err(|_| meta_err(k, "is not a number"))
        };
        if get("format")? != "ma-head-net-policy" {
            return Err(meta_err("format", "is not ma-head-net-policy"));
        }
        // Version 1 (the paper's MLP) predates the key; version 2 names the network.
        let set = match meta.get("format_version").map(String::as_str) {
            None | Some("1") => false,
            Some("2") if get("net")? == "set" => true,
            Some("2") => return Err(meta_err("net", "is not `set`")),
            Some(_) => return Err(meta_err("format_version", "is neither 1 nor 2")),
        };
        let layout = u16::try_from(num("obs_layout")?)
            .ok()
            .and_then(ObsLayout::from_version)
            .ok_or_else(|| {
                meta_err(
                    "obs_layout",
                    "is not 1, 2 or 3 (the layouts this runtime reads)",
                )
            })?;
        let method =
            Method::from_name(get("method")?).ok_or_else(|| meta_err("method", "unknown"))?;
        let intervals: Vec<u16> = get("intervals")?
            .split(',')
            .map(|s| {
                s.trim()
                    .parse()
                    .map_err(|_| meta_err("intervals", "malformed"))
            })
            .collect::<Result<_, _>>()?;
        let dims = Dims {
            n_uav: num("n_uav")?,
            n_gt: num("n_gt")?,
            n_int: intervals.len(),
            hidden: num("hidden")?,
            layout,
        };
        check_dims(&dims)?;
        let n_actors = num("n_actors")?;
        if n_actors == 0 || n_actors > onboard::MAX_UAV {
            return Err(meta_err("n_actors", "out of range"));
        }
        let h = dims.hidden;
        let tensor = |name: &str, shape: &[usize]| -> Result<Vec<f32>, ModelError> {
            let t = st
                .tensor(name)
                .map_err(|_| ModelError::TensorMissing(name.to_string()))?;
            if t.dtype() != Dtype::F32 || t.shape() != shape {
                return Err(ModelError::TensorShape {
                    name: name.to_string(),
                    want: shape.to_vec(),
                    dtype: t.dtype(),
                    shape: t.shape().to_vec(),
                });
            }
            Ok(t.data()
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect())
        };
        if set {
            let sd = SetDims {
                base: dims,
                h1: num("h1")?,
                embed: num("embed")?,
            };
            check_set_dims(&sd)?;
            let mut actors = Vec::new();
            for i in 0..n_actors {
                let mut a = FloatSetActor {
                    layers: sd.lengths().map(|(w, b)| (vec![0.0; w], vec![0.0; b])),
                    kappa: [0.0; 3],
                };
                let mut read = Vec::new();
                for (name, shape, _) in set_tensors(&sd, &a) {
                    read.push(tensor(&format!("actor{i}.{name}"), &shape)?);
                }
                set_from_tensors(&sd, &mut a, read);
                if !a
                    .layers
                    .iter()
                    .all(|(w, b)| w.iter().chain(b).all(|x| x.is_finite()))
                    || !a.kappa.iter().all(|x| x.is_finite())
                {
                    return Err(ModelError::NotFinite);
                }
                actors.push(a);
            }
            return Ok(FloatPolicy {
                dims,
                method,
                intervals,
                scenario: meta.get("scenario").cloned().unwrap_or_default(),
                actors: Vec::new(),
                set: Some(FloatSetNet {
                    h1: sd.h1,
                    embed: sd.embed,
                    actors,
                }),
            });
        }
        let mut actors = Vec::new();
        for i in 0..n_actors {
            let p = format!("actor{i}");
            let mut w3 = Vec::new();
            let mut b3 = Vec::new();
            for (name, n) in [
                ("head_sch", dims.n_sch()),
                ("head_tra", onboard::N_MOVES),
                ("head_int", dims.n_int),
                ("gate", 3),
            ] {
                w3.extend(tensor(&format!("{p}.{name}.weight"), &[n, h])?);
                b3.extend(tensor(&format!("{p}.{name}.bias"), &[n])?);
            }
            let k = tensor(&format!("{p}.kappa"), &[3])?;
            actors.push(FloatActor {
                w1: tensor(&format!("{p}.l1.weight"), &[h, dims.obs()])?,
                b1: tensor(&format!("{p}.l1.bias"), &[h])?,
                w2: tensor(&format!("{p}.l2.weight"), &[h, h])?,
                b2: tensor(&format!("{p}.l2.bias"), &[h])?,
                w3,
                b3,
                kappa: [k[0], k[1], k[2]],
            });
        }
        let all_finite = actors.iter().all(|a| {
            [&a.w1, &a.b1, &a.w2, &a.b2, &a.w3, &a.b3]
                .iter()
                .all(|v| v.iter().all(|x| x.is_finite()))
                && a.kappa.iter().all(|x| x.is_finite())
        });
        if !all_finite {
            return Err(ModelError::NotFinite);
        }
        Ok(FloatPolicy {
            dims,
            method,
            intervals,
            scenario: meta.get("scenario").cloned().unwrap_or_default(),
            actors,
            set: None,
        })
    }
}

/// The safetensors tensors of a GT-set actor, in file order: (name, shape, data). The head
/// layer is split as the MLP's is: "no GT", trajectory, interval and gate rows.
fn set_tensors<'a>(
    d: &SetDims,
    a: &'a FloatSetActor,
) -> Vec<(&'static str, Vec<usize>, &'a [f32])> {
    let (h1, e, c) = (d.h1, d.embed, d.base.hidden);
    let [(w1, b1), (w2, b2), (wc, bc), (wq, bq), (wh, bh)] = &a.layers;
    let mut t = vec![
        ("enc1.weight", vec![h1, SET_GT_INPUTS], &w1[..]),
        ("enc1.bias", vec![h1], &b1[..]),
        ("enc2.weight", vec![e, h1], &w2[..]),
        ("enc2.bias", vec![e], &b2[..]),
        ("context.weight", vec![c, d.context_in()], &wc[..]),
        ("context.bias", vec![c], &bc[..]),
        ("query.weight", vec![e, c], &wq[..]),
        ("query.bias", vec![e], &bq[..]),
    ];
    let mut off = 0;
    for (wn, bn, n) in [
        ("head_no_gt.weight", "head_no_gt.bias", 1),
        ("head_tra.weight", "head_tra.bias", onboard::N_MOVES),
        ("head_int.weight", "head_int.bias", d.base.n_int),
        ("gate.weight", "gate.bias", 3),
    ] {
        t.push((wn, vec![n, c], &wh[off * c..(off + n) * c]));
        t.push((bn, vec![n], &bh[off..off + n]));
        off += n;
    }
    t.push(("kappa", vec![3], &a.kappa[..]));
    t
}

/// Fills a GT-set actor from the tensors [`set_tensors`] names, read in its order.
fn set_from_tensors(d: &SetDims, a: &mut FloatSetActor, t: Vec<Vec<f32>>) {
    let mut t = t.into_iter();
    let mut next = || t.next().unwrap_or_default();
    for layer in a.layers.iter_mut().take(4) {
        layer.0 = next();
        layer.1 = next();
    }
    let (mut wh, mut bh) = (Vec::new(), Vec::new());
    for _ in 0..4 {
        wh.extend(next());
        bh.extend(next());
    }
    a.layers[4] = (wh, bh);
    let k = next();
    a.kappa = [k[0], k[1], k[2]];
    debug_assert_eq!(a.layers[4].1.len(), d.head_out());
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dims() -> Dims {
        Dims {
            n_uav: 2,
            n_gt: 5,
            n_int: 8,
            hidden: 16,
            layout: ObsLayout::V1,
        }
    }

    /// A policy with distinct, deterministic values in every tensor.
    fn patterned(d: Dims, n_actors: usize) -> FloatPolicy {
        let v = |n: usize, a: usize, k: usize| -> Vec<f32> {
            (0..n)
                .map(|i| ((i * 31 + a * 7 + k * 3) % 23) as f32 * 0.01 - 0.1)
                .collect()
        };
        let (i, h, o) = (d.obs(), d.hidden, d.out());
        let actors = (0..n_actors)
            .map(|a| FloatActor {
                w1: v(h * i, a, 1),
                b1: v(h, a, 2),
                w2: v(h * h, a, 3),
                b2: v(h, a, 4),
                w3: v(o * h, a, 5),
                b3: v(o, a, 6),
                kappa: [1.0; 3],
            })
            .collect();
        FloatPolicy {
            dims: d,
            method: Method::MaHeadNet,
            intervals: vec![1, 2, 5, 10, 20, 50, 100, 200],
            scenario: String::new(),
            actors,
            set: None,
        }
    }

    #[test]
    fn safetensors_round_trip_and_rejections() {
        let mut p = patterned(dims(), 2);
        p.scenario = "paper-k20-a1000".into();
        p.actors[1].kappa = [0.5, 2.0, 3.0];
        let bytes = p.to_safetensors();
        assert_eq!(FloatPolicy::from_safetensors(&bytes).unwrap(), p);
        // Byte-deterministic despite the hash-map metadata.
        for _ in 0..5 {
            assert_eq!(p.to_safetensors(), bytes);
        }
        assert!(FloatPolicy::from_safetensors(&bytes[..bytes.len() - 4]).is_err());
        assert!(FloatPolicy::from_safetensors(b"nonsense").is_err());
    }

    /// A GT-set policy (format version 2) round-trips with every tensor named as the module
    /// docs say; another version or network kind is refused by name; the f32 actor it gives
    /// serves any K ≤ K_max.
    #[test]
    fn set_policy_round_trip_and_rejections() {
        let d = Dims {
            n_uav: 3,
            n_gt: 12,
            n_int: 8,
            hidden: 16,
            layout: ObsLayout::V3,
        };
        let sd = SetDims {
            base: d,
            h1: 6,
            embed: 4,
        };
        let actors: Vec<FloatSetActor> = (0..2)
            .map(|a| FloatSetActor {
                layers: sd.lengths().map(|(w, b)| {
                    let v = |n: usize, k: usize| -> Vec<f32> {
                        (0..n)
                            .map(|i| ((i * 17 + a * 5 + k) % 29) as f32 * 0.01 - 0.14)
                            .collect()
                    };
                    (v(w, w), v(b, b + 1))
                }),
                kappa: [1.0 + a as f32, 2.0, 0.5],
            })
            .collect();
        let p = FloatPolicy {
            dims: d,
            method: Method::FixedGate,
            intervals: vec![1, 2, 5, 10, 20, 50, 100, 200],
            scenario: "s".into(),
            actors: Vec::new(),
            set: Some(FloatSetNet {
                h1: 6,
                embed: 4,
                actors,
            }),
        };
        let bytes = p.to_safetensors();
        assert_eq!(FloatPolicy::from_safetensors(&bytes).unwrap(), p);
        assert_eq!(p.to_safetensors(), bytes);
        let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
        let shape = |n: &str| st.tensor(n).unwrap().shape().to_vec();
        assert_eq!(shape("actor1.enc1.weight"), [6, SET_GT_INPUTS]);
        assert_eq!(shape("actor1.context.weight"), [16, 2 * 4 + 3 + 4 * 2]);
        assert_eq!(shape("actor0.head_no_gt.weight"), [1, 16]);
        assert_eq!(shape("actor0.gate.bias"), [3]);
        // The gate rows are the head's last three.
        let gate = st.tensor("actor0.gate.weight").unwrap().data().to_vec();
        let head = &p.set.as_ref().unwrap().actors[0].layers[4].0;
        let tail: Vec<u8> = head[head.len() - 48..]
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        assert_eq!(gate, tail);
        // Metadata edited in place (same length): refused, naming the key.
        let find = |hay: &[u8], needle: &[u8]| hay.windows(needle.len()).position(|w| w == needle);
        for (from, to, key) in [
            ("\"net\":\"set\"", "\"net\":\"sex\"", "net"),
            (
                "\"format_version\":\"2\"",
                "\"format_version\":\"9\"",
                "format_version",
            ),
        ] {
            let at = find(&bytes, from.as_bytes()).expect(from);
            let mut bad = bytes.clone();
            bad[at..at + to.len()].copy_from_slice(to.as_bytes());
            let e = FloatPolicy::from_safetensors(&bad).unwrap_err().to_string();
            assert!(e.contains(key), "{e}");
        }
        // One actor's network serves 1 ≤ K ≤ 12.
        let a = p.actor(1);
        assert!(a.dims_for(1).is_some() && a.dims_for(12).is_some());
        assert!(a.dims_for(13).is_none() && a.dims_for(0).is_none());
        assert_eq!(p.kappas(), vec![[1.0, 2.0, 0.5], [2.0, 2.0, 0.5]]);
    }
}
