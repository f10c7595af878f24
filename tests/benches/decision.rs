//! Host decision latency of the onboard runtime: the complete decision (observation, masks,
//! priors, network, fusion, selection) on the int8 and f32 paths, K ∈ {20, 40}, U = 2,
//! hidden 128, on views from a heuristic rollout.
#![allow(missing_docs)] // criterion_group! generates undocumented items.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use cross_crate_tests::{model, scenario};
use onboard::blob::{Method, QModel};
use onboard::decide::{decide, GREEDY};
use std::hint::black_box;
use trainer::compare::rollout_views;

fn decisions(c: &mut Criterion) {
    let mut group = c.benchmark_group("decision");
    for k in [20usize, 40] {
        let s = scenario(&format!("paper-k{k}-a1000"), &[]);
        let (fp, _, blob) = model(&s, Method::MaHeadNet, 128, true, 1);
        let q = QModel::new(&blob).unwrap();
        let params = s.onboard_params();
        let views = rollout_views(&s, "wi-lyap", 1, 64, 2).unwrap();
        let (qa, fa) = (q.actor(0), fp.actor(0));
        group.bench_function(BenchmarkId::new("int8", format!("K{k}")), |b| {
            let mut i = 0;
            b.iter(|| {
                i = (i + 1) % views.len();
                black_box(decide(&qa, &views[i], &params, GREEDY).unwrap().decision)
            })
        });
        group.bench_function(BenchmarkId::new("f32", format!("K{k}")), |b| {
            let mut i = 0;
            b.iter(|| {
                i = (i + 1) % views.len();
                black_box(decide(&fa, &views[i], &params, GREEDY).unwrap().decision)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, decisions);
criterion_main!(benches);
