//! The export of a trained policy: `policy.safetensors`, `policy.q8` (or the LSTM cells), and
//! `manifest.json` with the evaluation of every path on the held-out episodes.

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
        let mut t: HashMap<String, Tensor> = HashMap::new();
        let h = policy.dims.hidden;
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
        candle_core::safetensors::save(&t, cfg.out.join("policy.lstm.safetensors"))?;
        let mut p = SnapshotPolicy::new(cfg.method.name().into(), snap, true);
        let eval = RunSummary::new(
            "f32",
            &s.name,
            run_episodes(s, &mut p, cfg.eval_episodes, eval_seed, None)?,
        );
        (eval, None, None)
    } else {
        let q = quantize_policy(policy, s, 4, 250, cfg.seed ^ 0xCA11)?;
        let blob = q.to_blob();
        let blob_path = cfg.out.join("policy.q8");
        std::fs::write(&blob_path, &blob).at(&blob_path)?;
        let mut f32p = F32Policy::new(format!("{}-f32", cfg.method.name()), policy.clone());
        let eval_f32 = RunSummary::new(
            "f32",
            &s.name,
            run_episodes(s, &mut f32p, cfg.eval_episodes, eval_seed, None)?,
        );
        let mut q8p = Q8Policy::new(format!("{}-int8", cfg.method.name()), blob.clone())
            .map_err(ModelError)?;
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
        trainer_version: TRAINER_VERSION,
        profile: cfg.hyper.profile,
        hyper: cfg.hyper,
        kappa: policy.actors.iter().map(|a| a.kappa).collect(),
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
