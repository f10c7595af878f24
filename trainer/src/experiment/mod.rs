//! The paper's experiments (SPEC §7) as independent jobs, and their figures.
//!
//! A job is one (sweep point, method, seed). Its directory `OUT/jobs/<point>/<method>/seed<s>/`
//! holds, for a learned method, the training run of [`crate::train`] (metrics, checkpoint,
//! policies, manifest), and for every method `eval.json`: the greedy figures of the held-out
//! evaluation episodes. `eval.json` present means done. Experiments share jobs (the K=20,
//! d=1000 point is the base of three sweeps and a headline scenario), so `all` trains each once.
//!
//! | module | job |
//! | --- | --- |
//! | [`define`] | the experiments, jobs, protocols |
//! | [`point`] | sweep points: typed overrides, the training point |
//! | [`method`] | the methods: names, labels, colours |
//! | [`job_result`] | one job's result: `eval.json`'s schema, reading and writing it |
//! | [`job`] | running one job |
//! | [`schedule`] | many jobs: the union, worker threads, the cluster job list |
//! | [`lock`] | one process per job |
//! | [`load`] | reading results and training curves back |
//! | [`stats`] | smoothing windows, intervals, episodes to 90 % |
//! | [`rliable`] | IQM, probability of improvement, bootstrap intervals and their helpers |
//! | [`seed_intervals`] | intervals over seeds with coverage checked by simulation |
//! | [`intervals`] | `trainer stats`: every method at a point with those intervals |
//! | [`figures`] | each figure as a table, document or chart: final figures |
//! | [`curves`] | … training curves and the convergence claims |
//! | [`reliance`] | … rule reliance and claim 6 |
//! | [`table`] | tables and the CSV / markdown / PNG writers |
//! | [`collect`] | load → figures → files |

pub mod collect;
pub mod curves;
pub mod define;
pub mod figures;
pub mod intervals;
pub mod job;
pub mod job_result;
pub mod load;
pub mod lock;
pub mod method;
pub mod point;
pub mod reliance;
pub mod rliable;
pub mod schedule;
pub mod seed_intervals;
pub mod stats;
pub mod table;

pub use define::{
    Experiment, Job, MethodId, Override, Point, Protocol, Seeds, HEADLINE, HEADLINE_SEEDS,
    OTHER_SEEDS,
};
pub use job::{run_job, REGEN_DIR};
pub use job_result::{eval_from_manifest, EvalEpisode, JobResult};
pub use schedule::{emit_jobs, job_list, run_jobs};
