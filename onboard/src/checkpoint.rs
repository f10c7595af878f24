//! Which SP a UAV serves at a checkpoint (paper Section III-B; SPEC §3 step 5).
//!
//! At a checkpoint the UAV serves one SP: its scheduled GT's pending SP if it has one; else the
//! covered GT with a pending SP and the largest SP AoI that no other UAV has taken at this
//! checkpoint (ties: lower GT index); else none, and the LP transmission goes on.

/// Chooses the GT whose SP is served at this checkpoint.
///
/// All slices are indexed by GT and must have equal length K; entries past the shortest slice
/// are ignored, so mismatched input cannot panic. `scheduled` is the UAV's scheduled GT (`None`
/// for "no GT"), `covered` its coverage set, `pending` whether the GT's SP buffer holds a
/// packet, `aoi_sp` the current SP AoI, `taken` whether another UAV serves that SP right now.
pub fn choose_sp<A: PartialOrd + Copy>(
    scheduled: Option<usize>,
    covered: &[bool],
    pending: &[bool],
    aoi_sp: &[A],
    taken: &[bool],
) -> Option<usize> {
    let n = covered
        .len()
        .min(pending.len())
        .min(aoi_sp.len())
        .min(taken.len());
    if let Some(k) = scheduled {
        if k < n && pending[k] && !taken[k] {
            return Some(k);
        }
    }
    most_urgent(0..n, |k| covered[k], pending, aoi_sp, taken)
}

/// [`choose_sp`] for a UAV whose covered GTs are listed by index, ascending (what a caller
/// that checks many checkpoints per slot against the same coverage set saves: a scan of all
/// K GTs per checkpoint). Same result as [`choose_sp`] with the matching `covered` slice of
/// length K; indices past the shortest slice are ignored.
pub fn choose_sp_among<A: PartialOrd + Copy>(
    scheduled: Option<usize>,
    covered: &[usize],
    pending: &[bool],
    aoi_sp: &[A],
    taken: &[bool],
) -> Option<usize> {
    let n = pending.len().min(aoi_sp.len()).min(taken.len());
    if let Some(k) = scheduled {
        if k < n && pending[k] && !taken[k] {
            return Some(k);
        }
    }
    most_urgent(
        covered.iter().copied().filter(|&k| k < n),
        |_| true,
        pending,
        aoi_sp,
        taken,
    )
}

/// The GT among `candidates` (ascending; out-of-range indices skipped) with `covered`, a pending
/// SP not taken, and the largest SP AoI; strictly larger replaces, so the lower index wins ties
/// (and NaN never wins).
#[inline]
fn most_urgent<A: PartialOrd + Copy>(
    candidates: impl Iterator<Item = usize>,
    covered: impl Fn(usize) -> bool,
    pending: &[bool],
    aoi_sp: &[A],
    taken: &[bool],
) -> Option<usize> {
    let mut best: Option<(usize, A)> = None;
    for k in candidates {
        let (Some(&p), Some(&t), Some(&a)) = (pending.get(k), taken.get(k), aoi_sp.get(k)) else {
            continue;
        };
        if covered(k) && p && !t {
            match best {
                Some((_, b)) if !(a > b) => {}
                _ => best = Some((k, a)),
            }
        }
    }
    best.map(|(k, _)| k)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(
        scheduled: Option<usize>,
        pending: [bool; 4],
        aoi: [f32; 4],
        taken: [bool; 4],
        want: Option<usize>,
    ) {
        let covered = [true, true, false, true];
        assert_eq!(choose_sp(scheduled, &covered, &pending, &aoi, &taken), want);
        let ids = [0, 1, 3];
        assert_eq!(
            choose_sp_among(scheduled, &ids, &pending, &aoi, &taken),
            want
        );
    }

    #[test]
    fn scheduled_gt_first() {
        check(
            Some(0),
            [true, true, true, true],
            [0.1, 5.0, 9.0, 3.0],
            [false; 4],
            Some(0),
        );
    }

    #[test]
    fn most_urgent_covered_otherwise() {
        // GT 2 is more urgent but not covered.
        check(
            Some(0),
            [false, true, true, true],
            [0.1, 5.0, 9.0, 3.0],
            [false; 4],
            Some(1),
        );
        check(
            None,
            [false, true, true, true],
            [0.1, 2.0, 9.0, 3.0],
            [false; 4],
            Some(3),
        );
    }

    #[test]
    fn ties_go_to_lower_index_and_taken_is_skipped() {
        check(
            None,
            [false, true, false, true],
            [0.0, 3.0, 0.0, 3.0],
            [false; 4],
            Some(1),
        );
        check(
            None,
            [false, true, false, true],
            [0.0, 3.0, 0.0, 3.0],
            [false, true, false, false],
            Some(3),
        );
        check(
            Some(1),
            [false, true, false, false],
            [0.0, 3.0, 0.0, 0.0],
            [false, true, false, false],
            None,
        );
    }

    #[test]
    fn nothing_pending() {
        check(Some(0), [false; 4], [1.0; 4], [false; 4], None);
    }
}
