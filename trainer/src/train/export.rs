//! The export of a trained policy: `policy.safetensors`, `policy.q8` (blob format 3 for the
//! MLP, 4 for the GT-set network; the LSTM cells instead for LSTM-MAPPO), and `manifest.json`
//! with the evaluation of every path on the held-out episodes.

use super::*;

/// The held-out evaluation seed stream of a run seed, disjoint from the training episodes'
/// stream; the experiments evaluate the heuristics on it too, so every method meets the same
/// episodes.
pub fn eval_seed(seed: u64) -> u64 {
    host_sim::rng::mix(seed ^ 0xE7A1_5EED)
}

/// Writes `policy.safetensors`, `policy.q8` and `manifest.json` for a trained policy.
pub fn export(
    cfg: &TrainConfig,
    snap: &Snapshot,
    selection: Selection,
    training_time_s: f64,
    env_steps_per_s: f64,
) -> Result<Manifest> {
    let s = &cfg.scenario;
    let policy = &snap.policy;
    let policy_path = cfg.out.join("policy.safetensors");
    std::fs::write(&policy_path, policy.to_safetensors()).at(&policy_path)?;
    let eval_seed = eval_seed(cfg.seed);
    let mut sampled = SnapshotPolicy::new(format!("{}-sampled", cfg.method.name()), snap, false);
    let eval_sampled = RunSummary::new(
        "f32-sampled",
        &s.name,
        run_episodes(s, &mut sampled, cfg.eval_episodes, eval_seed, None)?,
    );
    let eval_rule_only = RunSummary::new(
        "rule-only",
        &s.name,
        run_episodes(
            s,
            &mut RuleOnly::default(),
            cfg.eval_episodes,
            eval_seed,
            None,
        )?,
    );
    let (eval_f32, eval_int8, agreement_figures) = if let Some(cells) = &snap.lstm {
        // The recurrent cells go beside the feed-forward parts; onboard cannot fly them.
        write_lstm(
            &cfg.out.join("policy.lstm.safetensors"),
            cells,
            policy.dims.hidden,
        )?;
        let mut p = SnapshotPolicy::new(cfg.method.name().into(), snap, true);
        let eval = RunSummary::new(
            "f32",
            &s.name,
            run_episodes(s, &mut p, cfg.eval_episodes, eval_seed, None)?,
        );
        (eval, None, None)
    } else {
        // Format 3 for the MLP, 4 for the GT-set network.
        let blob = quantized_blob(policy, s, 4, 250, cfg.seed ^ 0xCA11)?;
        let blob_path = cfg.out.join("policy.q8");
        std::fs::write(&blob_path, &blob).at(&blob_path)?;
        let mut f32p = F32Policy::new(format!("{}-f32", cfg.method.name()), policy.clone());
        let eval_f32 = RunSummary::new(
            "f32",
            &s.name,
            run_episodes(s, &mut f32p, cfg.eval_episodes, eval_seed, None)?,
        );
        let mut q8p = Q8Policy::new(format!("{}-int8", cfg.method.name()), blob.clone())?;
        let eval_int8 = RunSummary::new(
            "int8",
            &s.name,
            run_episodes(s, &mut q8p, cfg.eval_episodes, eval_seed, None)?,
        );
        let views = rollout_views(
            s,
            &format!("model-f32:{}", policy_path.display()),
            5,
            1000,
            eval_seed ^ 1,
        )?;
        let qm = onboard::blob::QModel::new(&blob)?;
        let a = agreement(policy, &qm, &s.onboard_params(), &views);
        (eval_f32, Some(eval_int8), Some(a))
    };
    let manifest = Manifest {
        scenario: s.clone(),
        method: cfg.method.name().into(),
        seed: cfg.seed,
        episodes: cfg.episodes,
        steps_per_episode: s.slots,
        envs: cfg.envs,
        hidden: cfg.hidden,
        obs_layout: cfg.obs_layout.version(),
        trainer_version: TRAINER_VERSION,
        profile: cfg.hyper.profile,
        hyper: cfg.hyper,
        kappa: policy.kappas(),
        selection,
        git_revision: git_revision(),
        training_time_s,
        env_steps_per_s,
        eval_f32,
        eval_sampled,
        eval_rule_only,
        eval_int8,
        agreement: agreement_figures,
    };
    let text = serde_json::to_string_pretty(&manifest)?;
    let path = cfg.out.join("manifest.json");
    std::fs::write(&path, text + "\n").at(&path)?;
    Ok(manifest)
}

/// Writes LSTM cells as `actor{i}.lstm.{w_ih, w_hh, b}` (`[4H, H]`, `[4H, H]`, `[4H]`).
fn write_lstm(path: &Path, cells: &[LstmWeights], h: usize) -> Result<()> {
    let mut t: HashMap<String, Tensor> = HashMap::new();
    for (i, c) in cells.iter().enumerate() {
        t.insert(
            format!("actor{i}.lstm.w_ih"),
            Tensor::from_slice(&c.w_ih, (4 * h, h), &Device::Cpu)?,
        );
        t.insert(
            format!("actor{i}.lstm.w_hh"),
            Tensor::from_slice(&c.w_hh, (4 * h, h), &Device::Cpu)?,
        );
        t.insert(
            format!("actor{i}.lstm.b"),
            Tensor::from_slice(&c.b, 4 * h, &Device::Cpu)?,
        );
    }
    candle_core::safetensors::save(&t, path).map_err(|e| Error::parse(path, e))
}

/// Reads the cells [`write_lstm`] wrote, one per actor in order.
fn read_lstm(path: &Path) -> Result<Vec<LstmWeights>> {
    let t =
        candle_core::safetensors::load(path, &Device::Cpu).map_err(|e| Error::parse(path, e))?;
    let get = |k: String| -> Result<Vec<f32>> {
        t.get(&k)
            .ok_or_else(|| Error::parse(path, format!("tensor {k} missing")))?
            .flatten_all()?
            .to_vec1::<f32>()
            .map_err(|e| Error::parse(path, e))
    };
    let mut cells = Vec::new();
    while t.contains_key(&format!("actor{}.lstm.b", cells.len())) {
        let i = cells.len();
        cells.push(LstmWeights {
            w_ih: get(format!("actor{i}.lstm.w_ih"))?,
            w_hh: get(format!("actor{i}.lstm.w_hh"))?,
            b: get(format!("actor{i}.lstm.b"))?,
        });
    }
    Ok(cells)
}

/// The exported policy of a finished run directory, as its rollouts fly it: `policy.safetensors`
/// and, for LSTM-MAPPO, the cells in `policy.lstm.safetensors`.
pub fn load_snapshot(dir: &Path) -> Result<Snapshot> {
    let path = dir.join("policy.safetensors");
    let policy = FloatPolicy::from_safetensors(&std::fs::read(&path).at(&path)?)
        .map_err(|e| Error::parse(&path, e))?;
    let lstm_path = dir.join("policy.lstm.safetensors");
    let lstm = if policy.method == Method::LstmMappo {
        Some(read_lstm(&lstm_path)?)
    } else {
        None
    };
    Ok(Snapshot { policy, lstm })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lstm_cells_round_trip() {
        let dir = std::env::temp_dir().join(format!("lstm-rt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let cells: Vec<LstmWeights> = (0..2).map(|i| LstmWeights::init(4, 3, i)).collect();
        let path = dir.join("policy.lstm.safetensors");
        write_lstm(&path, &cells, 4).unwrap();
        assert_eq!(read_lstm(&path).unwrap(), cells);
        std::fs::write(&path, b"garbage").unwrap();
        let e = read_lstm(&path).unwrap_err().to_string();
        assert!(e.contains("policy.lstm.safetensors"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
