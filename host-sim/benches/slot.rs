//! Simulator speed: one steady-state slot with each rule-based policy (targets at K = 40,
//! U = 2: ≤ 10 µs for every heuristic, ≤ 20 µs for rule-only), and WI-Lyap at other sizes.
//! `cargo bench -p host-sim --bench slot`.
#![allow(missing_docs)] // criterion_group! generates undocumented items.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use host_sim::policy::by_name;
use host_sim::scenario::Scenario;
use host_sim::sim::Env;
use std::hint::black_box;

fn slots(c: &mut Criterion) {
    let mut group = c.benchmark_group("slot");
    group.throughput(Throughput::Elements(1));
    let all = [
        "wi-lyap",
        "aoi-sto-lite",
        "aoi-hungarian",
        "rule-only",
        "random",
    ];
    for (k, u) in [(20, 2), (40, 2), (20, 4), (40, 4)] {
        let policies: &[&str] = if (k, u) == (40, 2) { &all } else { &all[..1] };
        for &policy in policies {
            let mut s = Scenario::builtin(&format!("paper-k{k}-a1000")).unwrap();
            s.num_uavs = u;
            // Never end: the benchmark measures steady-state slots.
            s.slots = usize::MAX;
            s.e_init_j = 1e15;
            let mut env = Env::new(&s, 7).unwrap();
            let mut pol = by_name(policy).unwrap();
            // Warm the queues and AoI up to a steady state.
            for _ in 0..200 {
                env.step(pol.as_mut(), false);
            }
            group.bench_function(BenchmarkId::new(policy, format!("K{k}-U{u}")), |b| {
                b.iter(|| black_box(env.step(pol.as_mut(), false)))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, slots);
criterion_main!(benches);
