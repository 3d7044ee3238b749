//! Scene-disjoint split assignment: every group (a scene, or a session with `--group session`)
//! goes whole to train, val or test, as close to 60:20:20 by example count as the group sizes
//! allow. Exhaustive for up to [`EXHAUSTIVE_MAX`] free groups; beyond, greedy then local search,
//! with a subset-sum lower bound on what any assignment could reach.

use super::Split;
use crate::rng::Rng;
use serde::Serialize;

/// Target shares in tenths: 6 : 2 : 2.
pub const TARGET_TENTHS: [u64; 3] = [6, 2, 2];
/// Up to this many unpinned groups the search tries every assignment (3^15 ≈ 14 M).
pub const EXHAUSTIVE_MAX: usize = 15;

/// One unit that must not be split.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Group {
    pub key: String,
    pub examples: u64,
    /// A split fixed by `--assign`.
    pub pin: Option<Split>,
}

/// How far an assignment is from the target, in exact integers. First the number of splits left
/// without examples (a split with no scene is useless, so three or more scenes always fill all
/// three), then for each split s the deviation `|10·count_s − tenths_s·N|`: the largest, then the
/// sum of squares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Cost {
    pub empty: u8,
    pub max_dev: u64,
    pub sum_sq: u128,
}

impl Cost {
    pub fn of(counts: [u64; 3]) -> Cost {
        let n: u64 = counts.iter().sum();
        let mut max_dev = 0;
        let mut sum_sq = 0u128;
        for s in 0..3 {
            let d = (10 * counts[s]).abs_diff(TARGET_TENTHS[s] * n);
            max_dev = max_dev.max(d);
            sum_sq += (d as u128) * (d as u128);
        }
        let empty = if n == 0 {
            0
        } else {
            counts.iter().filter(|&&c| c == 0).count() as u8
        };
        Cost {
            empty,
            max_dev,
            sum_sq,
        }
    }
    /// The largest deviation from the target in percentage points of the total `n`.
    pub fn max_dev_pp(&self, n: u64) -> f64 {
        if n == 0 {
            0.0
        } else {
            self.max_dev as f64 * 10.0 / n as f64
        }
    }
}

/// The outcome for one environment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Assignment {
    /// The split of each input group, in input order.
    #[serde(skip)]
    pub splits: Vec<Split>,
    /// Examples per split: train, val, test.
    pub counts: [u64; 3],
    /// "exhaustive" or "heuristic".
    pub method: &'static str,
    /// Largest deviation of the achieved shares from 60:20:20, percentage points.
    pub achieved_max_dev_pp: f64,
    /// The best any assignment of these groups could reach, ignoring pins, percentage points:
    /// exact when `best_is_exact`, else a lower bound.
    pub best_max_dev_pp: f64,
    pub best_is_exact: bool,
    /// The best assignment's shares (exact case only), to print next to the achieved ones.
    pub best_counts: Option<[u64; 3]>,
}

/// Assigns `groups` to splits. Deterministic for a given `seed`: the seed orders the search, so
/// it picks among equally good assignments.
pub fn assign(groups: &[Group], seed: u64) -> Assignment {
    let n: u64 = groups.iter().map(|g| g.examples).sum();
    let order = seeded_order(groups, seed);
    let free = groups.iter().filter(|g| g.pin.is_none()).count();
    let (splits, method) = if free <= EXHAUSTIVE_MAX {
        (exhaustive(groups, &order), "exhaustive")
    } else {
        (heuristic(groups, &order), "heuristic")
    };
    let counts = counts_of(groups, &splits);
    let cost = Cost::of(counts);
    // Best achievable without pins: exact by search when small enough, else a lower bound.
    let unpinned: Vec<Group> = groups
        .iter()
        .map(|g| Group {
            pin: None,
            ..g.clone()
        })
        .collect();
    let (best_dev, best_is_exact, best_counts) = if groups.len() <= EXHAUSTIVE_MAX {
        let best = exhaustive(&unpinned, &order);
        let c = counts_of(&unpinned, &best);
        (Cost::of(c).max_dev, true, Some(c))
    } else {
        (lower_bound(groups), false, None)
    };
    let best_dev = best_dev.min(cost.max_dev);
    Assignment {
        splits,
        counts,
        method,
        achieved_max_dev_pp: cost.max_dev_pp(n),
        best_max_dev_pp: Cost {
            empty: 0,
            max_dev: best_dev,
            sum_sq: 0,
        }
        .max_dev_pp(n),
        best_is_exact,
        best_counts,
    }
}

pub fn counts_of(groups: &[Group], splits: &[Split]) -> [u64; 3] {
    let mut c = [0u64; 3];
    for (g, s) in groups.iter().zip(splits) {
        c[s.index()] += g.examples;
    }
    c
}

/// Group indices in a seed-dependent order (Fisher–Yates), largest groups first within the
/// shuffle's ties so the searches see the big decisions early.
fn seeded_order(groups: &[Group], seed: u64) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..groups.len()).collect();
    let mut rng = Rng::new(seed);
    for i in (1..idx.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        idx.swap(i, j);
    }
    idx.sort_by_key(|&i| std::cmp::Reverse(groups[i].examples));
    idx
}

/// Tries every assignment of the unpinned groups; the first best one in `order` wins.
fn exhaustive(groups: &[Group], order: &[usize]) -> Vec<Split> {
    let mut base = [0u64; 3];
    let mut free = Vec::new();
    for &i in order {
        match groups[i].pin {
            Some(s) => base[s.index()] += groups[i].examples,
            None => free.push(i),
        }
    }
    let sizes: Vec<u64> = free.iter().map(|&i| groups[i].examples).collect();
    let mut cur = vec![0u8; free.len()];
    let mut best = (Cost::of(base), vec![0u8; free.len()]);
    let mut first = true;
    fn rec(
        k: usize,
        sizes: &[u64],
        counts: &mut [u64; 3],
        cur: &mut Vec<u8>,
        best: &mut (Cost, Vec<u8>),
        first: &mut bool,
    ) {
        if k == sizes.len() {
            let c = Cost::of(*counts);
            if *first || c < best.0 {
                *first = false;
                best.0 = c;
                best.1.clone_from(cur);
            }
            return;
        }
        for s in 0..3 {
            counts[s] += sizes[k];
            cur[k] = s as u8;
            rec(k + 1, sizes, counts, cur, best, first);
            counts[s] -= sizes[k];
        }
    }
    let mut counts = base;
    rec(0, &sizes, &mut counts, &mut cur, &mut best, &mut first);
    let mut out: Vec<Split> = groups
        .iter()
        .map(|g| g.pin.unwrap_or(Split::Train))
        .collect();
    for (j, &i) in free.iter().enumerate() {
        out[i] = Split::ALL[best.1[j] as usize];
    }
    out
}

/// Greedy (each group, largest first, to the split furthest below its target), then moves and
/// swaps of single groups while they lower the cost.
fn heuristic(groups: &[Group], order: &[usize]) -> Vec<Split> {
    let n: u64 = groups.iter().map(|g| g.examples).sum();
    let mut out: Vec<Split> = groups
        .iter()
        .map(|g| g.pin.unwrap_or(Split::Train))
        .collect();
    let mut counts = [0u64; 3];
    for g in groups {
        if let Some(s) = g.pin {
            counts[s.index()] += g.examples;
        }
    }
    let free: Vec<usize> = order
        .iter()
        .copied()
        .filter(|&i| groups[i].pin.is_none())
        .collect();
    for &i in &free {
        let s = (0..3)
            .max_by_key(|&s| {
                // Deficit in tenths; ties go to the earlier split.
                let want = TARGET_TENTHS[s] as i128 * n as i128;
                (want - 10 * counts[s] as i128, std::cmp::Reverse(s))
            })
            .expect("three splits");
        counts[s] += groups[i].examples;
        out[i] = Split::ALL[s];
    }
    let mut cost = Cost::of(counts);
    // Local search; each accepted step lowers the cost strictly, so it ends.
    loop {
        let mut best: Option<(Cost, usize, Option<usize>, usize)> = None;
        for (a, &i) in free.iter().enumerate() {
            let si = out[i].index();
            for t in 0..3 {
                if t == si {
                    continue;
                }
                let mut c = counts;
                c[si] -= groups[i].examples;
                c[t] += groups[i].examples;
                let k = Cost::of(c);
                if k < cost && best.as_ref().is_none_or(|b| k < b.0) {
                    best = Some((k, i, None, t));
                }
            }
            for &j in &free[a + 1..] {
                let sj = out[j].index();
                if sj == si {
                    continue;
                }
                let mut c = counts;
                c[si] = c[si] - groups[i].examples + groups[j].examples;
                c[sj] = c[sj] - groups[j].examples + groups[i].examples;
                let k = Cost::of(c);
                if k < cost && best.as_ref().is_none_or(|b| k < b.0) {
                    best = Some((k, i, Some(j), sj));
                }
            }
        }
        match best {
            None => break,
            Some((k, i, None, t)) => {
                counts[out[i].index()] -= groups[i].examples;
                counts[t] += groups[i].examples;
                out[i] = Split::ALL[t];
                cost = k;
            }
            Some((k, i, Some(j), _)) => {
                let (si, sj) = (out[i], out[j]);
                counts[si.index()] = counts[si.index()] - groups[i].examples + groups[j].examples;
                counts[sj.index()] = counts[sj.index()] - groups[j].examples + groups[i].examples;
                out[i] = sj;
                out[j] = si;
                cost = k;
            }
        }
    }
    out
}

/// A lower bound on the largest deviation any assignment can reach: for each split alone, the
/// closest subset sum of group sizes to its target (subset-sum by bitset).
pub fn lower_bound(groups: &[Group]) -> u64 {
    let n: u64 = groups.iter().map(|g| g.examples).sum();
    let words = (n as usize) / 64 + 1;
    let mut reach = vec![0u64; words];
    reach[0] = 1;
    for g in groups {
        let k = g.examples as usize;
        if k == 0 {
            continue;
        }
        let (ws, bs) = (k / 64, k % 64);
        for w in (0..words).rev() {
            let mut v = 0u64;
            if w >= ws {
                v = reach[w - ws] << bs;
                if bs > 0 && w > ws {
                    v |= reach[w - ws - 1] >> (64 - bs);
                }
            }
            reach[w] |= v;
        }
    }
    let sums: Vec<u64> = (0..=n)
        .filter(|&s| reach[s as usize / 64] >> (s % 64) & 1 == 1)
        .collect();
    (0..3)
        .map(|s| {
            sums.iter()
                .map(|&c| (10 * c).abs_diff(TARGET_TENTHS[s] * n))
                .min()
                .unwrap_or(0)
        })
        .max()
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn groups(sizes: &[u64]) -> Vec<Group> {
        sizes
            .iter()
            .enumerate()
            .map(|(i, &e)| Group {
                key: format!("g{i}"),
                examples: e,
                pin: None,
            })
            .collect()
    }

    /// Every assignment, by counting in base 3.
    fn brute_best(g: &[Group]) -> Cost {
        let mut best: Option<Cost> = None;
        for code in 0..3u64.pow(g.len() as u32) {
            let mut c = [0u64; 3];
            let mut x = code;
            for gi in g {
                if let Some(s) = gi.pin {
                    c[s.index()] += gi.examples;
                } else {
                    c[(x % 3) as usize] += gi.examples;
                }
                x /= 3;
            }
            let k = Cost::of(c);
            best = Some(best.map_or(k, |b: Cost| b.min(k)));
        }
        best.unwrap()
    }

    #[test]
    fn ten_equal_scenes_give_six_two_two() {
        let a = assign(&groups(&[100; 10]), 1);
        assert_eq!(a.counts, [600, 200, 200]);
        assert_eq!(a.achieved_max_dev_pp, 0.0);
        assert_eq!(a.method, "exhaustive");
    }

    #[test]
    fn three_equal_scenes_fill_every_split() {
        // 2 / 1 / 0 deviates less (20 pp) than 1 / 1 / 1 (26.7 pp) but leaves test empty.
        let a = assign(&groups(&[100, 100, 100]), 0);
        assert_eq!(a.counts, [100, 100, 100]);
        let b = assign(&groups(&[100, 100]), 0);
        assert_eq!(b.counts.iter().filter(|&&c| c == 0).count(), 1);
    }

    #[test]
    fn pins_are_kept() {
        let mut g = groups(&[100, 100, 100, 100, 100]);
        g[0].pin = Some(Split::Test);
        g[1].pin = Some(Split::Test);
        let a = assign(&g, 3);
        assert_eq!(a.splits[0], Split::Test);
        assert_eq!(a.splits[1], Split::Test);
        // Pins cost ratio: 40% test where 20% is best.
        assert!(a.achieved_max_dev_pp > a.best_max_dev_pp);
    }

    #[test]
    fn lower_bound_is_exact_for_one_split_at_a_time() {
        // Sizes 7 and 3: sums 0,3,7,10; train target 6 -> closest 7 -> |70-60| = 10.
        let lb = lower_bound(&groups(&[7, 3]));
        // val/test target 2: closest 3 -> |30-20| = 10, or 0 -> 20; train 10. Max = 10.
        assert_eq!(lb, 10);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn exhaustive_matches_brute_force(sizes in proptest::collection::vec(0u64..500, 1..8),
                                          pins in proptest::collection::vec(0u8..6, 8),
                                          seed in 0u64..1000) {
            let mut g = groups(&sizes);
            for (gi, p) in g.iter_mut().zip(&pins) {
                gi.pin = match p { 0 => Some(Split::Train), 1 => Some(Split::Test), _ => None };
            }
            let a = assign(&g, seed);
            prop_assert_eq!(Cost::of(a.counts), brute_best(&g));
            for (gi, s) in g.iter().zip(&a.splits) {
                if let Some(p) = gi.pin { prop_assert_eq!(p, *s); }
            }
            prop_assert_eq!(a.counts.iter().sum::<u64>(), sizes.iter().sum::<u64>());
        }

        #[test]
        fn deterministic_for_a_seed(sizes in proptest::collection::vec(1u64..500, 1..20), seed in 0u64..1000) {
            let g = groups(&sizes);
            prop_assert_eq!(assign(&g, seed).splits, assign(&g, seed).splits);
        }

        #[test]
        fn heuristic_is_sound_and_bound_holds(sizes in proptest::collection::vec(1u64..300, 16..40), seed in 0u64..100) {
            let g = groups(&sizes);
            let a = assign(&g, seed);
            prop_assert_eq!(a.method, "heuristic");
            let n: u64 = sizes.iter().sum();
            prop_assert_eq!(a.counts.iter().sum::<u64>(), n);
            // The bound never exceeds what was achieved.
            prop_assert!(a.best_max_dev_pp <= a.achieved_max_dev_pp + 1e-12);
            // Many small groups: within 1 percentage point of the bound.
            prop_assert!(a.achieved_max_dev_pp - a.best_max_dev_pp <= 1.0,
                "achieved {} bound {}", a.achieved_max_dev_pp, a.best_max_dev_pp);
        }

        #[test]
        fn lower_bound_never_exceeds_the_optimum(sizes in proptest::collection::vec(0u64..200, 1..8)) {
            let g = groups(&sizes);
            prop_assert!(lower_bound(&g) <= brute_best(&g).max_dev);
        }
    }
}
