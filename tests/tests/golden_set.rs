//! Blob format 4, the GT-set network (issue 42): the onboard int8 pass equals the std golden
//! model bit for bit at every K ≤ K_max, permuting the GTs permutes their logits exactly, the
//! int8 decisions follow the f32 ones, and bad blobs and views are refused by value.

use cross_crate_tests::{scenario, set_model, XorShift};
use host_sim::scenario::Scenario;
use onboard::blob::{BlobError, Method, NetLayout, QModel};
use onboard::decide::{decide, DecideError, Selection};
use onboard::mlp::Network;
use onboard::obs::{observe, ObsLayout};
use onboard::LocalView;
use trainer::compare::rollout_views;
use trainer::golden::set_forward;

fn obs_of(v: &LocalView, s: &Scenario, n_uav: usize) -> Vec<f32> {
    let mut o = vec![0.0f32; onboard::MAX_OBS];
    let n = observe(v, &s.onboard_params(), ObsLayout::V3, n_uav, &mut o);
    o.truncate(n);
    o
}

/// Compares onboard and golden on rollout views of every scenario in `at` (same U, any
/// K ≤ K_max) and on random observations; returns the number of comparisons.
#[allow(clippy::too_many_arguments)]
fn check(
    train: &Scenario,
    at: &[Scenario],
    method: Method,
    widths: (usize, usize, usize),
    k_max: usize,
    shared: bool,
    seed: u64,
) -> usize {
    let (c, h1, e) = widths;
    let (_, q, blob) = set_model(train, method, c, h1, e, k_max, shared, seed);
    let m = QModel::new(&blob).expect("the written blob validates");
    assert!(matches!(m.net(), NetLayout::Set(..)));
    assert_eq!(m.max_gts(), k_max);
    let d = q.dims;
    let mut inputs: Vec<(usize, Vec<f32>)> = Vec::new();
    for s in at {
        for v in rollout_views(s, "wi-lyap", 1, 150, seed).unwrap() {
            inputs.push((usize::from(v.id), obs_of(&v, s, d.base.n_uav)));
        }
    }
    // Random observations of every K from 0 to K_max, with values the observation never
    // produces (NaN, ±∞, huge) in a third of them.
    let mut rng = XorShift(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    for i in 0..400 {
        let k = i % (k_max + 1);
        // Every third round of K values is wild, so that every K meets them.
        let wild = (i / (k_max + 1)).is_multiple_of(3) || i.is_multiple_of(5);
        let o: Vec<f32> = (0..d.global() + 6 * k)
            .map(|_| {
                if wild {
                    rng.wild(-2.0, 12.0)
                } else {
                    rng.range(-1.0, 6.0)
                }
            })
            .collect();
        inputs.push((i % d.base.n_uav, o));
    }
    // Lengths `decide` never produces: shorter than the global part, a partial GT, more GTs
    // than K_max (onboard and golden both read the first K_max).
    for len in [
        0,
        3,
        d.global() - 1,
        d.global() + 3,
        d.global() + 6 * (k_max + 3),
    ] {
        let o: Vec<f32> = (0..len).map(|_| rng.range(-1.0, 6.0)).collect();
        inputs.push((0, o));
    }
    for (u, o) in &inputs {
        let a = if q.actors.len() == 1 { 0 } else { *u };
        let g = set_forward(&q.actors[a], &d, o);
        let mut logits = [0.0f32; onboard::MAX_OUT];
        let digest = m.actor(*u).forward_digest(o, &mut logits);
        assert_eq!(digest, g.digest, "digest of the intermediates");
        let bits: Vec<u32> = logits[..g.logits.len()]
            .iter()
            .map(|x| x.to_bits())
            .collect();
        let want: Vec<u32> = g.logits.iter().map(|x| x.to_bits()).collect();
        assert_eq!(bits, want, "dequantized logits");
        // The plain forward pass gives the same logits.
        let mut plain = [0.0f32; onboard::MAX_OUT];
        m.actor(*u).forward(o, &mut plain);
        assert_eq!(plain, logits);
    }
    inputs.len()
}

#[test]
fn int8_set_path_is_bit_exact_with_the_golden_model_at_every_k() {
    let k20 = scenario("paper-k20-a1000", &["layout=random"]);
    let mut n = check(
        &k20,
        &[
            k20.clone(),
            scenario("paper-k20-a1000", &["K=7", "layout=random"]),
            scenario("paper-k20-a1000", &["K=40", "d=1500"]),
        ],
        Method::MaHeadNet,
        (64, 24, 16),
        40,
        false,
        1,
    );
    let u3 = scenario("paper-k20-a500", &["U=3", "K=12"]);
    n += check(
        &u3,
        &[u3.clone(), scenario("paper-k20-a500", &["U=3", "K=5"])],
        Method::Mappo,
        (32, 16, 8),
        12,
        true,
        2,
    );
    let k128 = scenario("paper-k20-a2000", &["K=128", "T=200"]);
    n += check(
        &k128,
        std::slice::from_ref(&k128),
        Method::FixedGate,
        (128, 32, 32),
        128,
        true,
        3,
    );
    assert!(n > 2500, "{n} comparisons");
}

#[test]
fn permuted_gts_permute_their_int8_logits_bit_for_bit() {
    let s = scenario("paper-k20-a1000", &["layout=random"]);
    let (_, q, blob) = set_model(&s, Method::MaHeadNet, 64, 24, 16, 20, true, 4);
    let m = QModel::new(&blob).unwrap();
    let k = s.num_gts;
    let mut moved = 0;
    for v in rollout_views(&s, "wi-lyap", 1, 100, 4).unwrap() {
        let mut rev = v.clone();
        rev.gts.reverse();
        let (a, b) = (obs_of(&v, &s, 2), obs_of(&rev, &s, 2));
        let (mut la, mut lb) = ([0.0f32; onboard::MAX_OUT], [0.0f32; onboard::MAX_OUT]);
        m.actor(0).forward(&a, &mut la);
        m.actor(0).forward(&b, &mut lb);
        for i in 0..k {
            assert_eq!(la[i].to_bits(), lb[k - 1 - i].to_bits(), "GT {i}");
        }
        let out = q.dims.for_gts(k).unwrap().out();
        assert_eq!(la[k..out], lb[k..out]);
        moved += usize::from(la[..k].iter().any(|&x| x != la[0]));
    }
    assert!(
        moved > 100,
        "the logits differ between GTs in {moved} views"
    );
}

#[test]
fn int8_set_decisions_follow_the_f32_network() {
    let s = scenario("paper-k20-a1000", &["layout=random"]);
    let (fp, _, blob) = set_model(&s, Method::MaHeadNet, 64, 24, 16, 20, false, 6);
    let m = QModel::new(&blob).unwrap();
    let p = s.onboard_params();
    let (mut same, mut total) = (0, 0);
    for v in rollout_views(&s, "wi-lyap", 2, 300, 6).unwrap() {
        let u = usize::from(v.id);
        let f = decide::<_, rand_chacha::ChaCha8Rng>(&fp.actor(u), &v, &p, Selection::Greedy);
        let i = decide::<_, rand_chacha::ChaCha8Rng>(&m.actor(u), &v, &p, Selection::Greedy);
        let (f, i) = (f.unwrap(), i.unwrap());
        same += usize::from(f.decision == i.decision);
        total += 1;
    }
    let share = same as f64 / total as f64;
    assert!(
        share > 0.95,
        "int8 and f32 agree on {same} of {total} decisions"
    );
}

#[test]
fn a_view_beyond_k_max_is_refused() {
    let s = scenario("paper-k20-a1000", &["K=6"]);
    let (_, _, blob) = set_model(&s, Method::MaHeadNet, 32, 16, 8, 6, true, 7);
    let m = QModel::new(&blob).unwrap();
    let a = m.actor(0);
    assert!(a.dims_for(6).is_some() && a.dims_for(1).is_some());
    assert_eq!(a.dims_for(7), None);
    let big = scenario("paper-k20-a1000", &["K=7"]);
    let v = &rollout_views(&big, "wi-lyap", 1, 1, 1).unwrap()[0];
    let r = decide::<_, rand_chacha::ChaCha8Rng>(&a, v, &s.onboard_params(), Selection::Greedy);
    assert_eq!(r.unwrap_err(), DecideError::TooManyGts);
}

#[test]
fn bad_set_blobs_are_refused_by_value() {
    let s = scenario("paper-k20-a1000", &["K=6"]);
    let (_, q, blob) = set_model(&s, Method::MaHeadNet, 32, 16, 8, 6, true, 8);
    let h = q.header();
    let with = |f: &dyn Fn(&mut onboard::blob::SetHeader)| {
        let mut h2 = h;
        f(&mut h2);
        QModel::new(q.to_blob_with(&h2)).map(|_| ()).unwrap_err()
    };
    assert_eq!(with(&|h| h.net_kind = 2), BlobError::UnknownNetKind(2));
    assert_eq!(with(&|h| h.net_kind = 0), BlobError::UnknownNetKind(0));
    assert_eq!(with(&|h| h.k_max = 129), BlobError::KMaxTooLarge(129));
    assert_eq!(with(&|h| h.obs_layout = 2), BlobError::ObsLayoutMismatch(2));
    assert_eq!(with(&|h| h.h1 = 33), BlobError::BadDims);
    assert_eq!(with(&|h| h.gt_inputs = 6), BlobError::BadDims);
    assert_eq!(
        with(&|h| h.method = Method::LstmMappo),
        BlobError::BadHeader
    );
    // Neither one shared actor nor one per UAV (U = 2).
    assert_eq!(with(&|h| h.n_actors = 3), BlobError::BadDims);
    // The payload no longer matches a header with another width.
    assert_eq!(with(&|h| h.embed = 9), BlobError::BadLength);
    for (name, e) in [
        ("unknown kind", BlobError::UnknownNetKind(2)),
        ("K_max", BlobError::KMaxTooLarge(129)),
    ] {
        assert!(!e.to_string().is_empty(), "{name}");
    }
    // Truncations and single flipped bytes: refused, never a panic.
    for n in 0..blob.len() {
        assert!(QModel::new(&blob[..n]).is_err(), "truncated to {n}");
    }
    for i in (0..blob.len()).step_by(7) {
        let mut b = blob.clone();
        b[i] ^= 0x5A;
        assert!(QModel::new(&b).is_err(), "byte {i}");
    }
    // A shift out of range behind a valid CRC.
    let mut bad = q.clone();
    bad.actors[0].layers[2].shift[0] = 31;
    assert_eq!(
        QModel::new(bad.to_blob()).map(|_| ()).unwrap_err(),
        BlobError::BadQuantParams
    );
    // Every other quantization rule of the validator, each behind a valid CRC.
    type Fault<'a> = (&'a str, &'a dyn Fn(&mut cross_crate_tests::QuantSetActor));
    let faults: [Fault; 7] = [
        ("s_ctx NaN", &|a| a.s_ctx = f32::NAN),
        ("deq_sch 0", &|a| a.deq_sch = 0.0),
        ("deq_sch negative", &|a| a.deq_sch = -1e-6),
        ("a negative multiplier", &|a| a.layers[0].m[1] = -1),
        ("a head scale NaN", &|a| a.head_deq[2] = f32::NAN),
        ("kappa infinite", &|a| a.kappa[1] = f32::INFINITY),
        // A bias beyond the row's headroom: some int16 input would leave i32.
        ("sums beyond i32", &|a| a.layers[2].b[0] = i32::MAX),
    ];
    for (what, f) in faults {
        let mut bad = q.clone();
        f(&mut bad.actors[0]);
        assert_eq!(
            QModel::new(bad.to_blob()).map(|_| ()).unwrap_err(),
            BlobError::BadQuantParams,
            "{what}"
        );
    }
}

/// Calibrated at K = 20, a K_max = 40 model still follows its f32 network at K = 40 and K = 7
/// (the blob serves any K up to K_max, and its scales come from one K's rollouts).
#[test]
fn int8_set_decisions_follow_the_f32_network_at_other_k() {
    let s = scenario("paper-k20-a1000", &["layout=random"]);
    let (fp, _, blob) = set_model(&s, Method::MaHeadNet, 64, 24, 16, 40, false, 9);
    let m = QModel::new(&blob).unwrap();
    for k in ["K=40", "K=7"] {
        let at = scenario("paper-k20-a1000", &["layout=random", k]);
        let p = at.onboard_params();
        let (mut same, mut total) = (0, 0);
        for v in rollout_views(&at, "wi-lyap", 2, 300, 9).unwrap() {
            let u = usize::from(v.id);
            let f = decide::<_, rand_chacha::ChaCha8Rng>(&fp.actor(u), &v, &p, Selection::Greedy);
            let i = decide::<_, rand_chacha::ChaCha8Rng>(&m.actor(u), &v, &p, Selection::Greedy);
            same += usize::from(f.unwrap().decision == i.unwrap().decision);
            total += 1;
        }
        let share = same as f64 / total as f64;
        assert!(
            share > 0.9,
            "{k}: int8 and f32 agree on {same} of {total} decisions"
        );
        eprintln!("{k}: int8 and f32 agree on {same} of {total} decisions");
    }
}
