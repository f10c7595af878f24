//! Many jobs: the union of several experiments' jobs, running them on worker threads with
//! skip-if-done, and the job list and Slurm array for a cluster.

use super::define::Job;
use super::define::{Experiment, Protocol, Seeds};
use super::job::run_job;
use super::job_result::JobResult;
use crate::error::{At, Error, Result};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// The union of the jobs of `exps`, first occurrence first: heuristics (which take seconds),
/// then the learned jobs that train (minutes), then the learned jobs that only evaluate a
/// policy trained elsewhere under faults.
pub fn job_list(exps: &[Experiment], seeds: Seeds) -> Vec<Job> {
    let mut v: Vec<Job> = Vec::new();
    for e in exps {
        for j in e.jobs(seeds) {
            if !v.iter().any(|k| k.id() == j.id()) {
                v.push(j);
            }
        }
    }
    let rank = |j: &Job| match (j.method.is_learned(), j.trained_by().is_some()) {
        (false, _) => 0,
        (true, false) => 1,
        (true, true) => 2,
    };
    v.sort_by_key(rank);
    v
}

/// Runs `jobs` on `workers` threads (each training single-threaded); a failed job does not
/// stop the others. Returns the failures as (job id, message).
pub fn run_jobs(
    jobs: &[Job],
    proto: Protocol,
    out: &Path,
    workers: usize,
    progress: bool,
) -> Vec<(String, Error)> {
    // Done = a result of this protocol; a result of another one goes to `run_job`, which
    // reports it instead of skipping it silently.
    let done = |j: &Job| {
        std::fs::read_to_string(j.dir(out).join("eval.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<JobResult>(&t).ok())
            .is_some_and(|r| proto.produced(&r, j.method))
    };
    let mut todo: Vec<&Job> = jobs.iter().filter(|j| !done(j)).collect();
    // Evaluations of a policy that is already trained take seconds: run them before any
    // training, so their figures come first (the order is otherwise `jobs`').
    todo.sort_by_key(|j| {
        let ready = j.trained_by().is_some_and(|t| done(&t));
        !ready && j.method.is_learned()
    });
    let bar = if progress {
        indicatif::ProgressBar::new(todo.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{elapsed_precise} [{bar:30}] {pos}/{len} jobs  {msg}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..workers.clamp(1, todo.len().max(1)) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some(job) = todo.get(i) else { break };
                let r = run_job(job, proto, out);
                bar.inc(1);
                match r {
                    Ok(()) => bar.set_message(format!("done {}", job.id())),
                    Err(e) => {
                        bar.println(format!("job {} failed: {e}", job.id()));
                        if let Ok(mut f) = failures.lock() {
                            f.push((job.id(), e));
                        }
                    }
                }
            });
        }
    });
    bar.finish();
    failures.into_inner().unwrap_or_default()
}

/// Writes `jobs-<name>.txt` (one shell command per job, each runnable anywhere the repository
/// is checked out) and `jobs-<name>.slurm` (a Slurm array whose task i runs line i) into `out`.
/// Returns the two paths.
pub fn emit_jobs(
    name: &str,
    jobs: &[Job],
    out: &Path,
    quick: bool,
    seeds: Seeds,
) -> Result<(PathBuf, PathBuf)> {
    std::fs::create_dir_all(out)
        .at(out)
        .map_err(|e| e.context("--out"))?;
    let o = out.display().to_string();
    let q = if quick { " --quick" } else { "" };
    let seeds = seeds.flag();
    let mut lines = String::new();
    for j in jobs {
        lines.push_str(&format!(
            "\"${{TRAINER:-trainer}}\" experiment {name} --out '{o}'{seeds}{q} --job '{}'\n",
            j.id()
        ));
    }
    let txt = out.join(format!("jobs-{name}.txt"));
    std::fs::write(&txt, &lines).at(&txt)?;
    let slurm = format!(
        "#!/bin/bash\n\
         # One array task per line of jobs-{name}.txt; each job trains single-threaded and\n\
         # skips itself if its eval.json exists, so resubmitting resumes an interrupted sweep.\n\
         # Submit from the repository root after `cargo build --release -p trainer`:\n\
         #   sbatch {o}/jobs-{name}.slurm\n\
         # then merge: target/release/trainer experiment {name} --out '{o}'{seeds}{q} --collect\n\
         #SBATCH --job-name=ma-head-net-{name}\n\
         #SBATCH --array=1-{n}\n\
         #SBATCH --cpus-per-task=1\n\
         #SBATCH --mem=2G\n\
         #SBATCH --time=06:00:00\n\
         #SBATCH --output=slurm-%A_%a.out\n\
         set -euo pipefail\n\
         cd \"${{SLURM_SUBMIT_DIR:-.}}\"\n\
         export TRAINER=\"${{TRAINER:-target/release/trainer}}\"\n\
         sed -n \"${{SLURM_ARRAY_TASK_ID}}p\" '{o}/jobs-{name}.txt' | bash\n",
        n = jobs.len().max(1)
    );
    let sl = out.join(format!("jobs-{name}.slurm"));
    std::fs::write(&sl, slurm).at(&sl)?;
    Ok((txt, sl))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_trains_each_job_once_heuristics_first() {
        let jobs = job_list(&Experiment::ALL, Seeds::Each(2));
        let mut ids: Vec<String> = jobs.iter().map(Job::id).collect();
        let n = ids.len();
        ids.sort();
        ids.dedup();
        assert_eq!(ids.len(), n);
        let first_learned = jobs.iter().position(|j| j.method.is_learned()).unwrap();
        assert!(jobs[first_learned..].iter().all(|j| j.method.is_learned()));
        // 20 distinct points; rule reliance adds no point of its own beyond K=20, d=2000.
        let points: std::collections::BTreeSet<&str> =
            jobs.iter().map(|j| j.point.id.as_str()).collect();
        assert_eq!(points.len(), 20);
        assert_eq!(n, 20 * 9 * 2);
        // The protocol's plan: three seeds everywhere, seven more at the four headline scenarios.
        assert_eq!(
            job_list(&Experiment::ALL, Seeds::Protocol).len(),
            20 * 9 * 3 + 4 * 9 * 7
        );
    }

    #[test]
    fn emitted_jobs_are_one_command_per_line_and_a_matching_array() {
        let dir = std::env::temp_dir().join(format!("emit-{}", std::process::id()));
        let jobs = Experiment::VsArea.jobs(Seeds::Each(1));
        let (txt, slurm) = emit_jobs("vs-area", &jobs, &dir, true, Seeds::Each(1)).unwrap();
        let lines: Vec<String> = std::fs::read_to_string(txt)
            .unwrap()
            .lines()
            .map(String::from)
            .collect();
        assert_eq!(lines.len(), 36);
        assert!(lines[0].contains("experiment vs-area") && lines[0].contains("--job"));
        assert!(lines[0].contains("--quick") && lines[0].contains("--seeds 1"));
        let s = std::fs::read_to_string(slurm).unwrap();
        assert!(s.contains("#SBATCH --array=1-36"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
