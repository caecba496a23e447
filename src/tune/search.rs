//! The search (SPEC §14.3): a coarse scan of each dimension across its bounds (a few
//! points, one dimension at a time), then a compass search on log scales. From the
//! best point so far, each dimension in turn (in an order drawn from the seed at every
//! sweep) is tried one step up and one step down; a better point is taken at once and
//! the same move tried again from it. A sweep that finds nothing better halves every
//! step; the search ends when every step is below its dimension's smallest, or the
//! budget is spent. A point is better when it improves on the best fold by fold,
//! beyond what the spread of the folds explains ([`improves`]); so the best point is
//! never worse than the start, the first point scored.

use super::space::{moved, scan_points, Dimension, Point};
use crate::error::Result;

/// Why the search ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// Every step fell below its dimension's smallest.
    Converged,
    /// The evaluations of the budget were spent.
    Evaluations,
    /// The seconds of the budget passed.
    Seconds,
}

/// SplitMix64: the order of the dimensions in each sweep (no other randomness).
struct Order(u64);

impl Order {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// 0..n in an order drawn uniformly (Fisher–Yates).
    fn shuffled(&mut self, n: usize) -> Vec<usize> {
        let mut order: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            let j = (self.next() % (i as u64 + 1)) as usize;
            order.swap(i, j);
        }
        order
    }
}

/// What scores a point: its loss on each fold of a batch (lower is better), always in
/// the same order; `Ok(Err(stop))` once the budget has run out, the point not scored.
pub(crate) trait Objective {
    fn losses(&mut self, point: &Point) -> Result<Result<Vec<f64>, Stop>>;
    /// The search has taken `point` as its best.
    fn taken(&mut self, point: &Point);
}

/// How many standard errors of the mean a point's fold-by-fold improvement must reach.
pub(crate) const IMPROVEMENT_Z: f64 = 1.0;

/// Whether losses `candidate` improve on `best`, fold by fold: the mean of the paired
/// differences δ_d = candidate_d − best_d is below 0 and below one standard error of
/// that mean, −sd(δ)/√n (sd with n − 1; SPEC §14.3). A change of the parameters that
/// the folds do not support beyond their spread is not made.
pub(crate) fn improves(candidate: &[f64], best: &[f64]) -> bool {
    let n = candidate.len() as f64;
    let deltas: Vec<f64> = candidate.iter().zip(best).map(|(c, b)| c - b).collect();
    let mean = deltas.iter().sum::<f64>() / n;
    if mean.is_nan() || mean >= 0.0 {
        return false;
    }
    if deltas.len() < 2 {
        return true;
    }
    let variance = deltas.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (n - 1.0);
    mean < -IMPROVEMENT_Z * (variance / n).sqrt()
}

/// The best point found, and why the search ended.
pub(crate) struct Found {
    pub point: Point,
    pub stop: Stop,
}

/// Points already scored, with their losses (a point is never scored twice).
struct Memo(Vec<(Point, Vec<f64>)>);

impl Memo {
    /// The losses of `point`, from the memo or the objective; Err: the budget is spent.
    fn losses(
        &mut self,
        objective: &mut dyn Objective,
        point: &Point,
    ) -> Result<Result<Vec<f64>, Stop>> {
        if let Some((_, l)) = self.0.iter().find(|(p, _)| same(p, point)) {
            return Ok(Ok(l.clone()));
        }
        let l = objective.losses(point)?;
        if let Ok(l) = &l {
            self.0.push((point.clone(), l.clone()));
        }
        Ok(l)
    }
}

fn same(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// The coarse scan (SPEC §14.3): each dimension in turn, in their order, over its
/// [`scan_points`] with the others at the best so far; of the points that improve on
/// that best, the lowest mean loss is taken. Err: the budget ran out (the best so far
/// is kept in `best`).
fn scan(
    dims: &[Dimension],
    best: &mut (Point, Vec<f64>),
    memo: &mut Memo,
    objective: &mut dyn Objective,
) -> Result<std::result::Result<(), Stop>> {
    let mean = |l: &[f64]| l.iter().sum::<f64>() / l.len() as f64;
    for (i, dim) in dims.iter().enumerate() {
        let mut pick: Option<(Point, Vec<f64>)> = None;
        for y in scan_points(dim, best.0[i]) {
            let mut candidate = best.0.clone();
            candidate[i] = y;
            let losses = match memo.losses(objective, &candidate)? {
                Ok(l) => l,
                Err(stop) => {
                    take(best, pick, objective);
                    return Ok(Err(stop));
                }
            };
            if improves(&losses, &best.1)
                && pick.as_ref().is_none_or(|(_, p)| mean(&losses) < mean(p))
            {
                pick = Some((candidate, losses));
            }
        }
        take(best, pick, objective);
    }
    Ok(Ok(()))
}

/// `pick`, if any, becomes the best.
fn take(
    best: &mut (Point, Vec<f64>),
    pick: Option<(Point, Vec<f64>)>,
    objective: &mut dyn Objective,
) {
    if let Some(pick) = pick {
        objective.taken(&pick.0);
        *best = pick;
    }
}

/// The compass search from `start` (whose losses are known), `seed` drawing the
/// order of the dimensions; `steps`, the first steps (each dimension's own by default);
/// with `coarse`, after a coarse scan ([`scan`]) from `start`.
pub(crate) fn compass(
    dims: &[Dimension],
    start: Point,
    start_losses: Vec<f64>,
    seed: u64,
    steps: Option<Vec<f64>>,
    coarse: bool,
    objective: &mut dyn Objective,
) -> Result<Found> {
    let mut order = Order(seed);
    let mut best = (start.clone(), start_losses.clone());
    let mut memo = Memo(vec![(start, start_losses)]);
    if coarse {
        if let Err(stop) = scan(dims, &mut best, &mut memo, objective)? {
            return Ok(Found {
                point: best.0,
                stop,
            });
        }
    }
    let mut steps = steps.unwrap_or_else(|| dims.iter().map(|d| d.first_step).collect());
    loop {
        let live: Vec<usize> = (0..dims.len())
            .filter(|&i| steps[i] >= dims[i].last_step)
            .collect();
        if live.is_empty() {
            return Ok(Found {
                point: best.0,
                stop: Stop::Converged,
            });
        }
        let mut improved = false;
        for pick in order.shuffled(live.len()) {
            let i = live[pick];
            for sign in [1.0, -1.0] {
                // From the best point, this move as long as it keeps paying.
                let mut moved_once = false;
                loop {
                    let mut candidate = best.0.clone();
                    candidate[i] = moved(&dims[i], best.0[i], sign * steps[i]);
                    if same(&candidate, &best.0) {
                        break;
                    }
                    let losses = match memo.losses(objective, &candidate)? {
                        Ok(l) => l,
                        Err(stop) => {
                            return Ok(Found {
                                point: best.0,
                                stop,
                            })
                        }
                    };
                    if improves(&losses, &best.1) {
                        objective.taken(&candidate);
                        best = (candidate, losses);
                        improved = true;
                        moved_once = true;
                    } else {
                        break;
                    }
                }
                if moved_once {
                    break; // the other direction cannot be better from here
                }
            }
        }
        if !improved {
            steps.iter_mut().for_each(|s| *s /= 2.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tune::space::Knob;
    use proptest::prelude::*;

    fn dim(
        name: &str,
        knob: Knob,
        (lower, upper): (f64, f64),
        zero: bool,
        first: f64,
    ) -> Dimension {
        Dimension {
            name: name.into(),
            knob,
            lower: lower.log10(),
            upper: upper.log10(),
            zero,
            first_step: first,
            last_step: 0.01,
        }
    }

    /// θ_τ, θ_I, α and one σ, with the bounds and steps of SPEC §14.3.
    fn dims() -> Vec<Dimension> {
        vec![
            dim(
                "theta_tau",
                Knob::ThetaTau,
                (0.02, 2.0),
                false,
                2f64.log10(),
            ),
            dim("theta_i", Knob::ThetaI, (1e-14, 0.5), true, 2.0),
            dim("alpha", Knob::Alpha, (1e-6, 0.5), true, 1.0),
            Dimension {
                lower: -2.0,
                upper: 1.0,
                ..dim(
                    "sigma.s",
                    Knob::Sigma(vec![0]),
                    (1.0, 1.0),
                    false,
                    2f64.log10(),
                )
            },
        ]
    }

    /// A loss with two basins on 16 folds: a shallow one, narrow, around `local`, and
    /// the deepest around `global`, where θ_τ matters most (a step of the compass
    /// search from the shallow one does not reach it); each fold sees it with its own
    /// scale. Scores at most `budget` points.
    struct TwoBasins {
        local: Point,
        global: Point,
        budget: usize,
        scored: usize,
    }

    impl TwoBasins {
        fn value(&self, x: &Point) -> f64 {
            let finite = |v: f64| if v.is_finite() { v } else { -16.0 };
            let distance = |centre: &Point, weights: [f64; 4]| -> f64 {
                x.iter()
                    .zip(centre)
                    .zip(weights)
                    .map(|((&a, &c), w)| w * (finite(a) - finite(c)).powi(2))
                    .sum()
            };
            let local = 1.0 + 20.0 * distance(&self.local, [1.0, 0.01, 0.1, 1.0]);
            let global = 0.5 + distance(&self.global, [2.0, 0.0005, 0.002, 0.1]);
            local.min(global)
        }
    }

    impl Objective for TwoBasins {
        fn losses(&mut self, point: &Point) -> Result<Result<Vec<f64>, Stop>> {
            if self.scored == self.budget {
                return Ok(Err(Stop::Evaluations));
            }
            self.scored += 1;
            let v = self.value(point);
            Ok(Ok((0..16).map(|d| v * (1.0 + 0.05 * d as f64)).collect()))
        }
        fn taken(&mut self, _: &Point) {}
    }

    fn search(coarse: bool, local: Point, global: Point) -> (f64, Found) {
        let mut objective = TwoBasins {
            local: local.clone(),
            global,
            budget: 60,
            scored: 0,
        };
        let start_losses = objective.losses(&local).unwrap().unwrap();
        let found = compass(
            &dims(),
            local,
            start_losses,
            3,
            None,
            coarse,
            &mut objective,
        )
        .unwrap();
        (objective.value(&found.point), found)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// From a start in a shallow basin of the score, the coarse scan finds the
        /// deep one (within 60 points), wherever in the bounds the two lie; the
        /// compass search alone stays in the shallow one.
        #[test]
        fn the_coarse_scan_escapes_a_shallow_basin(
            local_tau in -0.3f64..0.3, global_tau in -1.7f64..-1.2,
            local_i in -4.0f64..-1.0, global_i in -14.0f64..-6.0,
            local_alpha in -1.5f64..-0.5, global_alpha in -6.0f64..-2.0,
            local_sigma in 0.3f64..0.6, global_sigma in -0.6f64..-0.3,
        ) {
            let local = vec![local_tau, local_i, local_alpha, local_sigma];
            let global = vec![global_tau, global_i, global_alpha, global_sigma];
            let (alone, _) = search(false, local.clone(), global.clone());
            prop_assert!(alone >= 1.0, "the compass search alone left the shallow basin");
            let (scanned, found) = search(true, local, global);
            prop_assert!(scanned < 0.6, "score {scanned} at {:?}", found.point);
        }

        /// The scan's points along a dimension lie within its bounds (or at 0 where
        /// reachable), in increasing order, never the current value; θ_τ, θ_I and α
        /// are scanned from bound to bound, σ from ¼ to 4 times its start.
        #[test]
        fn the_scan_points_span_the_bounds(pick in 0usize..4, at in 0.0f64..1.0) {
            let d = &dims()[pick];
            let x = moved(d, d.lower + at * (d.upper - d.lower), 0.0);
            let points = scan_points(d, x);
            for w in points.windows(2) {
                prop_assert!(w[0] < w[1], "{points:?}");
            }
            for &y in &points {
                prop_assert!(y.to_bits() != x.to_bits());
                prop_assert!((y >= d.lower && y <= d.upper) || (d.zero && y == f64::NEG_INFINITY));
            }
            let wanted: &[f64] = match d.knob {
                Knob::Sigma(_) => &[0.25, 0.5, 2.0, 4.0],
                Knob::ThetaTau => &[0.02, 0.0632, 0.2, 0.632, 2.0],
                Knob::ThetaI => &[0.0, 1e-14, 2.66e-11, 7.07e-8, 1.88e-4, 0.5],
                Knob::Alpha => &[0.0, 1e-6, 2.66e-5, 7.07e-4, 0.0188, 0.5],
            };
            let values: Vec<f64> = points.iter().map(|&y| if y.is_finite() {
                crate::tune::space::round_significant(10f64.powf(y))
            } else { 0.0 }).collect();
            for v in wanted {
                prop_assert!(values.contains(v) || (x.is_finite() && crate::tune::space::round_significant(10f64.powf(x)) == *v),
                    "{v} not in {values:?}");
            }
        }
    }
}
