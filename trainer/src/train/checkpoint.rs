//! `checkpoint.safetensors`: every variable, the Adam moments, the named counters and the best
//! validated policy, written atomically after every episode round and restored on `--resume`
//! with every tensor's shape and dtype checked.

use super::*;

/// Checkpoint names of an actor's variables.
pub(super) fn actor_vars(a: &ActorVars) -> Vec<(&'static str, &candle_core::Var)> {
    let mut v = vec![
        ("w1", &a.w1),
        ("b1", &a.b1),
        ("w2", &a.w2),
        ("b2", &a.b2),
        ("wh", &a.wh),
        ("bh", &a.bh),
        ("wg", &a.wg),
        ("bg", &a.bg),
        ("kappa", &a.kappa),
    ];
    if let Some(l) = &a.lstm {
        v.extend([("lstm_ih", &l.w_ih), ("lstm_hh", &l.w_hh), ("lstm_b", &l.b)]);
    }
    v
}

/// Checkpoint names of a GT-set actor's variables.
pub(super) fn set_actor_vars(a: &SetActorVars) -> Vec<(&'static str, &candle_core::Var)> {
    let [(w1, b1), (w2, b2)] = &a.enc;
    vec![
        ("enc1_w", w1),
        ("enc1_b", b1),
        ("enc2_w", w2),
        ("enc2_b", b2),
        ("ctx_w", &a.ctx.0),
        ("ctx_b", &a.ctx.1),
        ("query_w", &a.query.0),
        ("query_b", &a.query.1),
        ("head_w", &a.head.0),
        ("head_b", &a.head.1),
        ("gate_w", &a.gate.0),
        ("gate_b", &a.gate.1),
        ("kappa", &a.kappa),
    ]
}

/// The named counters of a checkpoint.
pub(super) fn checkpoint_counters(l: &Learner, p: &Progress) -> [(&'static str, f64); 7] {
    [
        ("rounds", p.rounds as f64),
        ("updates", p.updates as f64),
        ("adam_steps", l.adam.t as f64),
        ("vnorm_mean", l.vnorm.mean),
        ("vnorm_mean_sq", l.vnorm.mean_sq),
        ("vnorm_debias", l.vnorm.debias),
        ("elapsed_s", p.elapsed),
    ]
}

/// Checkpoint: every variable, the Adam moments, and the counters, in one safetensors file
/// written to a temporary name and renamed (a crash mid-write leaves the previous one intact).
pub(super) fn save_checkpoint(
    dir: &Path,
    l: &Learner,
    progress: &Progress,
    fingerprint: &str,
) -> Result<()> {
    let mut t: HashMap<String, Tensor> = HashMap::new();
    if let Some(b) = &progress.best {
        save_best(&mut t, b)?;
    }
    for (i, a) in l.actors.iter().enumerate() {
        for (n, v) in actor_vars(a) {
            t.insert(format!("actor{i}.{n}"), v.as_tensor().clone());
        }
    }
    for (i, a) in l.set_actors.iter().enumerate() {
        for (n, v) in set_actor_vars(a) {
            t.insert(format!("set{i}.{n}"), v.as_tensor().clone());
        }
    }
    for (i, (w, b)) in l.critic.layers.iter().enumerate() {
        t.insert(format!("critic{i}.w"), w.as_tensor().clone());
        t.insert(format!("critic{i}.b"), b.as_tensor().clone());
    }
    for (i, (m, v)) in l.adam.m.iter().zip(&l.adam.v).enumerate() {
        t.insert(format!("adam.m{i}"), m.clone());
        t.insert(format!("adam.v{i}"), v.clone());
    }
    // Counters, one named scalar each (f64; every count is far below 2^53).
    for (name, v) in checkpoint_counters(l, progress) {
        t.insert(format!("meta.{name}"), Tensor::new(&[v], &Device::Cpu)?);
    }
    let fp: Vec<u8> = fingerprint.bytes().collect();
    t.insert(
        "fingerprint".into(),
        Tensor::new(fp.as_slice(), &Device::Cpu)?,
    );
    let tmp = dir.join("checkpoint.tmp.safetensors");
    candle_core::safetensors::save(&t, &tmp)?;
    let path = dir.join("checkpoint.safetensors");
    std::fs::rename(&tmp, &path).at(&path)
}

/// Where a run stands: episode rounds and updates done, wall time so far, the best validated
/// policy.
#[derive(Debug, Clone, Default)]
pub(super) struct Progress {
    pub(super) rounds: u64,
    pub(super) updates: u64,
    pub(super) elapsed: f64,
    pub(super) best: Option<Best>,
}

/// The best validated policy so far.
#[derive(Debug, Clone)]
pub(super) struct Best {
    pub(super) snap: Snapshot,
    pub(super) episode: u64,
    pub(super) objective: f64,
}

pub(super) fn save_best(t: &mut HashMap<String, Tensor>, b: &Best) -> Result<()> {
    let cpu = &Device::Cpu;
    let vec = |v: &[f32]| Tensor::new(v, cpu);
    for (i, a) in b.snap.policy.actors.iter().enumerate() {
        for (n, v) in [
            ("w1", &a.w1),
            ("b1", &a.b1),
            ("w2", &a.w2),
            ("b2", &a.b2),
            ("w3", &a.w3),
            ("b3", &a.b3),
        ] {
            t.insert(format!("best.actor{i}.{n}"), vec(v)?);
        }
        t.insert(format!("best.actor{i}.kappa"), vec(&a.kappa)?);
    }
    for (i, a) in b.snap.policy.set.iter().flat_map(|s| &s.actors).enumerate() {
        for (j, (w, bias)) in a.layers.iter().enumerate() {
            t.insert(format!("best.set{i}.w{j}"), vec(w)?);
            t.insert(format!("best.set{i}.b{j}"), vec(bias)?);
        }
        t.insert(format!("best.set{i}.kappa"), vec(&a.kappa)?);
    }
    for (i, c) in b.snap.lstm.iter().flatten().enumerate() {
        for (n, v) in [("w_ih", &c.w_ih), ("w_hh", &c.w_hh), ("b", &c.b)] {
            t.insert(format!("best.lstm{i}.{n}"), vec(v)?);
        }
    }
    t.insert(
        "best.meta".into(),
        Tensor::new(&[b.episode as f64, b.objective], cpu)?,
    );
    Ok(())
}

/// The best policy stored in a checkpoint, shaped like `template` (the initial snapshot).
pub(super) fn load_best(
    t: &HashMap<String, Tensor>,
    template: &Snapshot,
    path: &Path,
) -> Result<Option<Best>> {
    let Some(meta) = t.get("best.meta") else {
        return Ok(None);
    };
    let bad = |k: &str| Error::parse(path, format!("tensor {k} missing or of the wrong size"));
    let get = |k: String, len: usize| -> Result<Vec<f32>> {
        t.get(&k)
            .and_then(|x| x.to_vec1::<f32>().ok())
            .filter(|v| v.len() == len)
            .ok_or_else(|| bad(&k))
    };
    let meta: Vec<f64> = meta.to_vec1().map_err(|_| bad("best.meta"))?;
    let [episode, objective] = meta[..] else {
        return Err(bad("best.meta"));
    };
    let mut snap = template.clone();
    for (i, a) in snap.policy.actors.iter_mut().enumerate() {
        for (n, v) in [
            ("w1", &mut a.w1),
            ("b1", &mut a.b1),
            ("w2", &mut a.w2),
            ("b2", &mut a.b2),
            ("w3", &mut a.w3),
            ("b3", &mut a.b3),
        ] {
            *v = get(format!("best.actor{i}.{n}"), v.len())?;
        }
        let k = get(format!("best.actor{i}.kappa"), 3)?;
        a.kappa = [k[0], k[1], k[2]];
    }
    for (i, a) in snap
        .policy
        .set
        .iter_mut()
        .flat_map(|s| &mut s.actors)
        .enumerate()
    {
        for (j, (w, bias)) in a.layers.iter_mut().enumerate() {
            // The scheduling bias's empty matrix is stored empty.
            *w = get(format!("best.set{i}.w{j}"), w.len())?;
            *bias = get(format!("best.set{i}.b{j}"), bias.len())?;
        }
        let k = get(format!("best.set{i}.kappa"), 3)?;
        a.kappa = [k[0], k[1], k[2]];
    }
    for (i, c) in snap.lstm.iter_mut().flatten().enumerate() {
        for (n, v) in [
            ("w_ih", &mut c.w_ih),
            ("w_hh", &mut c.w_hh),
            ("b", &mut c.b),
        ] {
            *v = get(format!("best.lstm{i}.{n}"), v.len())?;
        }
    }
    Ok(Some(Best {
        snap,
        episode: episode as u64,
        objective,
    }))
}

/// Restores a checkpoint into `l`; returns where the run stands.
pub(super) fn load_checkpoint(
    dir: &Path,
    l: &mut Learner,
    template: &Snapshot,
    fingerprint: &str,
) -> Result<Option<Progress>> {
    let path = dir.join("checkpoint.safetensors");
    if !path.exists() {
        return Ok(None);
    }
    let at = |e: &dyn std::fmt::Display| Error::parse(&path, e);
    let t = candle_core::safetensors::load(&path, &l.dev).map_err(|e| at(&e))?;
    let get = |k: &str| {
        t.get(k)
            .cloned()
            .ok_or_else(|| Error::parse(&path, format!("tensor {k} missing")))
    };
    // A tensor that must have the shape and dtype of `like`.
    let shaped = |k: &str, like: &Tensor| {
        let x = get(k)?;
        if x.dims() != like.dims() || x.dtype() != like.dtype() {
            return Err(Error::parse(
                &path,
                format!(
                    "tensor {k} is {:?} {:?}, want {:?} {:?}",
                    x.dtype(),
                    x.dims(),
                    like.dtype(),
                    like.dims()
                ),
            ));
        }
        Ok(x)
    };
    let fp: Vec<u8> = get("fingerprint")?.to_vec1().map_err(|e| at(&e))?;
    if fp != fingerprint.as_bytes() {
        return Err(Error::parse(
            &path,
            format!(
                "checkpoint of a different run ({}), not resuming",
                String::from_utf8_lossy(&fp)
            ),
        ));
    }
    for (i, a) in l.actors.iter().enumerate() {
        for (n, v) in actor_vars(a) {
            v.set(&shaped(&format!("actor{i}.{n}"), v.as_tensor())?)
                .map_err(|e| at(&e))?;
        }
    }
    for (i, a) in l.set_actors.iter().enumerate() {
        for (n, v) in set_actor_vars(a) {
            v.set(&shaped(&format!("set{i}.{n}"), v.as_tensor())?)
                .map_err(|e| at(&e))?;
        }
    }
    for (i, (w, b)) in l.critic.layers.iter().enumerate() {
        w.set(&shaped(&format!("critic{i}.w"), w.as_tensor())?)
            .map_err(|e| at(&e))?;
        b.set(&shaped(&format!("critic{i}.b"), b.as_tensor())?)
            .map_err(|e| at(&e))?;
    }
    for i in 0..l.adam.m.len() {
        l.adam.m[i] = shaped(&format!("adam.m{i}"), &l.adam.m[i])?;
        l.adam.v[i] = shaped(&format!("adam.v{i}"), &l.adam.v[i])?;
    }
    let meta: Vec<f64> = if t.contains_key("meta") {
        // Checkpoints before named counters: one positional tensor in the same order.
        get("meta")?.to_vec1().map_err(|e| at(&e))?
    } else {
        checkpoint_counters(l, &Progress::default())
            .iter()
            .map(|(name, _)| {
                let k = format!("meta.{name}");
                get(&k)?
                    .to_vec1::<f64>()
                    .ok()
                    .filter(|v| v.len() == 1)
                    .map(|v| v[0])
                    .ok_or_else(|| Error::parse(&path, format!("tensor {k} is not one f64")))
            })
            .collect::<Result<_>>()?
    };
    let [rounds, updates, adam_t, mean, mean_sq, debias, elapsed] = meta[..] else {
        return Err(Error::parse(
            &path,
            format!("tensor meta has {} entries, want 7", meta.len()),
        ));
    };
    l.adam.t = adam_t as u64;
    l.vnorm = ValueNorm {
        mean,
        mean_sq,
        debias,
    };
    Ok(Some(Progress {
        rounds: rounds as u64,
        updates: updates as u64,
        elapsed,
        best: load_best(&t, template, &path)?,
    }))
}
