//! Exact joint assignment of distinct GTs to a group of UAVs (the scheduling prior's
//! k*(t) = argmax_k Σ_{j∈{u}∪𝒩_u} C^sch_{j,k_j}, paper Section IV-C-1).
//!
//! Rules (SPEC §4): every UAV may get "no GT" (score 0); a GT of score ≤ 0 is never assigned;
//! the assignment maximizes the summed score; ties go to the lexicographically smallest vector
//! of GT indices ordered by UAV id, "no GT" counting as K. Every UAV of the group runs the same
//! computation on the same numbers, so every UAV gets the same assignment.
//!
//! Method (written by hand: no crate does exact assignment without allocation):
//! 1. Candidate pruning: UAV j only needs its n best GTs (n = group size), ordered by
//!    (score desc, index asc). Exchange argument: if j held a GT outside that list, one of the
//!    n listed GTs is free of the other n − 1 UAVs and scores at least as much; if strictly more
//!    the assignment was not optimal, if equal it has a lower index, so the assignment was not
//!    lexicographically smallest.
//! 2. Depth-first search over UAVs in id order, candidates in ascending GT index then "no GT",
//!    i.e. in lexicographic order, with a branch-and-bound cut. The bound adds the per-UAV best
//!    scores in the same order as a leaf adds its scores, so by monotonicity of rounded addition
//!    it is never below any leaf beneath it: the cut `bound < best` is exact even in floating
//!    point, and equal-value leaves are compared lexicographically.
//!
//! Cost: at most (n + 1)^n leaves (9 for U = 2, 625 for U = 4), far fewer with the cut.

use crate::config::{MAX_GT, MAX_UAV};
use crate::real::Real;
use heapless::Vec;

/// The assignment of a group of UAVs (indexed by position in the id-ordered group).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Assignment {
    targets: [u16; MAX_UAV],
    len: usize,
    num_gts: u16,
}

impl Assignment {
    /// The GT assigned to group member `j`, or `None` for "no GT" (also for `j` out of range).
    #[inline]
    pub fn target(&self, j: usize) -> Option<usize> {
        match self.targets.get(j) {
            Some(&k) if j < self.len && k < self.num_gts => Some(k as usize),
            _ => None,
        }
    }

    /// Number of UAVs in the group.
    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the group is empty.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

type Candidates<F> = Vec<(u16, F), MAX_UAV>;

/// Inserts `item` into `list`, kept sorted by score descending (earlier entries win ties) and
/// cut to `cap` entries. Written with checked accesses only, so no panic path remains.
/// Swaps `s[i − 1]` and `s[i]` if both exist (no panic path).
fn swap_down<T>(s: &mut [T], i: usize) {
    if i == 0 {
        return;
    }
    if let Some(pair) = s.get_mut(i - 1..=i) {
        if let Ok([a, b]) = <&mut [T; 2]>::try_from(pair) {
            core::mem::swap(a, b);
        }
    }
}

/// Stable insertion sort by key, for the ≤ 8-element lists of this module (the core sorts
/// keep panic paths for inconsistent orderings).
fn sort_small_by_key<T: Copy, K: Ord>(s: &mut [T], key: impl Fn(&T) -> K) {
    for i in 1..s.len() {
        let mut j = i;
        while j > 0 {
            match (s.get(j - 1), s.get(j)) {
                (Some(a), Some(b)) if key(a) > key(b) => swap_down(s, j),
                _ => break,
            }
            j -= 1;
        }
    }
}

fn insert_sorted<F: Real>(list: &mut Candidates<F>, cap: usize, item: (u16, F)) {
    let pos = list
        .iter()
        .position(|&(_, t)| item.1 > t)
        .unwrap_or(list.len());
    if pos >= cap {
        return;
    }
    if list.len() >= cap {
        list.pop();
    }
    if list.push(item).is_err() {
        return;
    }
    let s = list.as_mut_slice();
    let mut i = s.len().saturating_sub(1);
    while i > pos {
        swap_down(s, i);
        i -= 1;
    }
}

struct Search<'a, F> {
    cands: &'a [Candidates<F>],
    best_score: &'a [F],
    n: usize,
    no_gt: u16,
    cur: [u16; MAX_UAV],
    best: [u16; MAX_UAV],
    best_val: F,
}

impl<F: Real> Search<'_, F> {
    fn bound(&self, j: usize, acc: F) -> F {
        let mut b = acc;
        for m in self.best_score.iter().take(self.n).skip(j) {
            b = b + *m;
        }
        b
    }

    fn leaf(&mut self, acc: F) {
        let better = acc > self.best_val
            // Entries past n stay "no GT" in both, so whole arrays compare like their prefixes.
            || (acc == self.best_val && self.cur < self.best);
        if better {
            self.best_val = acc;
            self.best = self.cur;
        }
    }

    fn dfs(&mut self, j: usize, used: u128, acc: F) {
        if j == self.n {
            self.leaf(acc);
            return;
        }
        let Some(list) = self.cands.get(j) else {
            return;
        };
        for &(k, s) in list.iter() {
            if used & (1u128 << k) != 0 {
                continue;
            }
            let a = acc + s;
            if self.bound(j + 1, a) < self.best_val {
                continue;
            }
            if let Some(c) = self.cur.get_mut(j) {
                *c = k;
            }
            self.dfs(j + 1, used | (1u128 << k), a);
        }
        if self.bound(j + 1, acc) >= self.best_val {
            if let Some(c) = self.cur.get_mut(j) {
                *c = self.no_gt;
            }
            self.dfs(j + 1, used, acc);
        }
    }
}

/// Computes the optimal assignment for a group of `n_uav` UAVs (clamped to [`MAX_UAV`]) over
/// `n_gt` GTs (clamped to [`MAX_GT`]); `score(j, k)` is C^sch of member j for GT k.
/// Non-finite or non-positive scores are treated as 0 (never assigned).
pub fn best_assignment<F: Real>(
    n_uav: usize,
    n_gt: usize,
    score: impl Fn(usize, usize) -> F,
) -> Assignment {
    let n = n_uav.min(MAX_UAV);
    let n_gt = n_gt.min(MAX_GT);
    let zero = F::from_f64(0.0);
    let no_gt = n_gt as u16;
    let mut cands: [Candidates<F>; MAX_UAV] = Default::default();
    let mut best_score = [zero; MAX_UAV];
    for j in 0..n {
        // Keep the n best (score desc, index asc) in a small sorted list.
        let list = &mut cands[j];
        for k in 0..n_gt {
            let s = score(j, k);
            if !(s.is_finite() && s > zero) {
                continue;
            }
            insert_sorted(list, n, (k as u16, s));
        }
        best_score[j] = list.first().map_or(zero, |&(_, s)| s);
        sort_small_by_key(list.as_mut_slice(), |&(k, _)| k);
    }
    // Greedy incumbent (each UAV in order takes its best free candidate) to sharpen the cut.
    let mut greedy = [no_gt; MAX_UAV];
    let mut used = 0u128;
    let mut greedy_val = zero;
    for j in 0..n {
        let mut pick: Option<(u16, F)> = None;
        for &(k, s) in cands[j].iter() {
            if used & (1u128 << k) == 0 && pick.is_none_or(|(_, t)| s > t) {
                pick = Some((k, s));
            }
        }
        if let Some((k, s)) = pick {
            greedy[j] = k;
            used |= 1u128 << k;
            greedy_val = greedy_val + s;
        }
    }
    let mut search = Search {
        cands: &cands[..n],
        best_score: &best_score[..n],
        n,
        no_gt,
        cur: [no_gt; MAX_UAV],
        best: greedy,
        best_val: greedy_val,
    };
    search.dfs(0, 0, zero);
    Assignment {
        targets: search.best,
        len: n,
        num_gts: no_gt,
    }
}

/// The group {u} ∪ 𝒩_u of a view, ordered by UAV id: positions, and the index of the UAV
/// itself within the group.
pub fn group(view: &crate::view::LocalView) -> (Vec<(f32, f32), MAX_UAV>, usize) {
    let mut members: Vec<(u8, f32, f32), MAX_UAV> = Vec::new();
    let _ = members.push((view.id, view.x, view.y));
    for n in &view.neighbors {
        if members.push((n.id, n.x, n.y)).is_err() {
            break;
        }
    }
    sort_small_by_key(members.as_mut_slice(), |m| m.0);
    let me = members.iter().position(|m| m.0 == view.id).unwrap_or(0);
    let mut positions: Vec<(f32, f32), MAX_UAV> = Vec::new();
    for &(_, x, y) in &members {
        let _ = positions.push((x, y));
    }
    (positions, me)
}

/// This UAV's target in the joint assignment of its group: `score(x, y, k)` is the score of
/// GT k for a group member at (x, y). Every member computes the same assignment.
pub fn own_target<F: Real>(
    view: &crate::view::LocalView,
    score: impl Fn(f32, f32, usize) -> F,
) -> Option<usize> {
    let (members, me) = group(view);
    let a = best_assignment(members.len(), view.num_gts(), |j, k| match members.get(j) {
        Some(&(x, y)) => score(x, y, k),
        None => F::from_f64(0.0),
    });
    a.target(me)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(scores: &[&[f32]], want: &[Option<usize>]) {
        let n_gt = scores[0].len();
        let a = best_assignment(scores.len(), n_gt, |j, k| scores[j][k]);
        let got: [Option<usize>; MAX_UAV] = core::array::from_fn(|j| a.target(j));
        assert_eq!(&got[..scores.len()], want, "scores {scores:?}");
    }

    #[test]
    fn joint_beats_greedy() {
        // Greedy would give UAV 0 GT 0 (0.9) and UAV 1 GT 1 (0.1): 1.0. Optimum: 0.8 + 0.85.
        check(&[&[0.9, 0.8], &[0.85, 0.1]], &[Some(1), Some(0)]);
    }

    #[test]
    fn zero_scores_are_never_assigned() {
        check(&[&[0.0, 0.0], &[0.0, 0.5]], &[None, Some(1)]);
        check(&[&[0.0, 0.0], &[0.0, 0.0]], &[None, None]);
    }

    #[test]
    fn ties_take_the_lexicographically_smallest() {
        // Both (0,1) and (1,0) sum to 2: the smaller vector (0,1) wins.
        check(&[&[1.0, 1.0], &[1.0, 1.0]], &[Some(0), Some(1)]);
        // One GT for two UAVs with equal scores: UAV 0 takes it ("no GT" counts as K).
        check(&[&[1.0], &[1.0]], &[Some(0), None]);
    }

    #[test]
    fn nan_is_treated_as_zero() {
        check(&[&[f32::NAN, 0.2], &[f32::INFINITY, 0.1]], &[Some(1), None]);
    }

    #[test]
    fn matches_brute_force() {
        // Pseudo-random 3×6 score matrices against exhaustive search in lexicographic order.
        let mut stream = crate::test_rng::xorshift(0x1234_5678);
        // Coarse values so that ties occur.
        let mut next = || (stream() % 5) as f32 * 0.25;
        for _ in 0..300 {
            let mut m = [[0.0f32; 6]; 3];
            for row in m.iter_mut() {
                for v in row.iter_mut() {
                    *v = next();
                }
            }
            let a = best_assignment(3, 6, |j, k| m[j][k]);
            let mut best = (-1.0f32, [6u16; 3]);
            for a0 in 0..7u16 {
                for a1 in 0..7u16 {
                    for a2 in 0..7u16 {
                        let v = [a0, a1, a2];
                        let mut seen = [false; 6];
                        let mut ok = true;
                        let mut sum = 0.0f32;
                        for (j, &k) in v.iter().enumerate() {
                            if k < 6 {
                                ok &= !seen[k as usize] && m[j][k as usize] > 0.0;
                                seen[k as usize] = true;
                                sum += m[j][k as usize];
                            }
                        }
                        if ok && (sum > best.0 || (sum == best.0 && v < best.1)) {
                            best = (sum, v);
                        }
                    }
                }
            }
            for j in 0..3 {
                let want = if best.1[j] < 6 {
                    Some(best.1[j] as usize)
                } else {
                    None
                };
                assert_eq!(a.target(j), want, "matrix {m:?}");
            }
        }
    }
}
