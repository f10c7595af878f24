//! Greedy validation during training and the choice of the exported policy (the best validated
//! one in the default profile, the last one in the paper profile).

use super::checkpoint::Best;
use super::*;

/// The validation episodes' seed stream of a run seed: apart from the training episodes
/// (`episode_seed(seed, e)`) and the held-out evaluation ([`eval_seed`]).
pub fn validation_seed(seed: u64) -> u64 {
    host_sim::rng::mix(seed ^ 0x0A11_DA7E)
}

/// Mean greedy (objective, return) of a policy on the validation episodes.
pub(super) fn validate(snap: &Snapshot, cfg: &TrainConfig) -> Result<(f64, f64)> {
    // Greedy decisions of the input-major copy are the onboard f32 path's bit for bit.
    let mut p = SnapshotPolicy::new("validation".into(), snap, true);
    mean_objective(cfg, &mut p)
}

pub(super) fn mean_objective(cfg: &TrainConfig, p: &mut dyn Policy) -> Result<(f64, f64)> {
    let n = cfg.hyper.validation_episodes.max(1);
    let eps = run_episodes(&cfg.scenario, p, n, validation_seed(cfg.seed), None)?;
    let k = eps.len().max(1) as f64;
    Ok((
        eps.iter().map(|e| e.objective).sum::<f64>() / k,
        eps.iter().map(|e| e.ret).sum::<f64>() / k,
    ))
}

/// Validates `snap` after `episode` training episodes, appends the row to `validation.csv`
/// and keeps it in `progress.best` if it is the best so far.
pub(super) fn validate_into(
    cfg: &TrainConfig,
    snap: &Snapshot,
    episode: u64,
    progress: &mut Progress,
) -> Result<()> {
    let (objective, ret) = validate(snap, cfg)?;
    let best = progress
        .best
        .as_ref()
        .is_none_or(|b| objective < b.objective);
    if best {
        progress.best = Some(Best {
            snap: snap.clone(),
            episode,
            objective,
        });
    }
    let row = ValidationRow {
        episode,
        objective,
        ret,
        best,
    };
    append(&cfg.out.join("validation.csv"), &row.to_csv_line())
}

/// The policy to export after the last round (`last` the policy it left) and why: with
/// `select_best`, the final policy is validated (the loop validates at the start of rounds) and
/// the best validated one is exported; otherwise the last one.
pub(super) fn choose_export(
    cfg: &TrainConfig,
    last: Snapshot,
    progress: &mut Progress,
) -> Result<(Snapshot, Selection)> {
    let trained = progress.rounds * cfg.envs.max(1) as u64;
    if !cfg.hyper.select_best {
        return Ok((
            last,
            Selection {
                rule: "last".into(),
                episode: trained,
                validation_objective: None,
                rule_only_validation_objective: None,
            },
        ));
    }
    let path = cfg.out.join("validation.csv");
    restart_csv(&path, VALIDATION_HEADER, |e| e < trained)?;
    validate_into(cfg, &last, trained, progress)?;
    let (rule, _) = mean_objective(cfg, &mut RuleOnly::default())?;
    let b = progress
        .best
        .clone()
        .ok_or_else(|| Error::Config("no policy was validated".into()))?;
    Ok((
        b.snap,
        Selection {
            rule: "best-validation".into(),
            episode: b.episode,
            validation_objective: Some(b.objective),
            rule_only_validation_objective: Some(rule),
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    /// The validation, held-out evaluation and training episodes of run seeds 1–20 never share
    /// an episode seed (200 validation and evaluation episodes per run, 1 000 training ones):
    /// choices made on validation episodes never see a test episode.
    #[test]
    fn validation_evaluation_and_training_seeds_never_overlap() {
        use host_sim::rng::episode_seed;
        let (mut val, mut test, mut train) = (HashSet::new(), HashSet::new(), HashSet::new());
        for run in 1..=20u64 {
            for e in 0..200 {
                val.insert(episode_seed(validation_seed(run), e));
                test.insert(episode_seed(eval_seed(run), e));
            }
            for e in 0..1000 {
                train.insert(episode_seed(run, e));
            }
        }
        assert_eq!((val.len(), test.len(), train.len()), (4000, 4000, 20000));
        assert!(val.is_disjoint(&test));
        assert!(val.is_disjoint(&train));
        assert!(test.is_disjoint(&train));
    }

    /// With `layout = "random"` a layout is its episode seed's, so the three streams fly
    /// disjoint maps: no validation or held-out layout is ever trained on (run seeds 1–5, 50
    /// validation and evaluation episodes each, 1 000 training episodes each; a layout compared
    /// by the bits of its GT positions).
    #[test]
    fn random_layouts_of_validation_evaluation_and_training_never_overlap() {
        use host_sim::rng::episode_seed;
        use host_sim::sim::episode_layout;
        let mut s = host_sim::scenario::Scenario::builtin("paper-k20-a1000").unwrap();
        s.set("layout=random").unwrap();
        let key = |seed: u64| -> Vec<(u64, u64)> {
            episode_layout(&s, seed)
                .iter()
                .map(|&(x, y, _)| (x.to_bits(), y.to_bits()))
                .collect()
        };
        let (mut val, mut test, mut train) = (HashSet::new(), HashSet::new(), HashSet::new());
        for run in 1..=5u64 {
            for e in 0..50 {
                val.insert(key(episode_seed(validation_seed(run), e)));
                test.insert(key(episode_seed(eval_seed(run), e)));
            }
            for e in 0..1000 {
                train.insert(key(episode_seed(run, e)));
            }
        }
        assert_eq!((val.len(), test.len(), train.len()), (250, 250, 5000));
        assert!(val.is_disjoint(&test));
        assert!(val.is_disjoint(&train));
        assert!(test.is_disjoint(&train));
    }
}
