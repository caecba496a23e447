//! The search (SPEC §14.3): a compass search on log scales. From the best point so
//! far, each dimension in turn (in an order drawn from the seed at every sweep) is
//! tried one step up and one step down; a better point is taken at once and the same
//! move tried again from it. A sweep that finds nothing better halves every step; the
//! search ends when every step is below its dimension's smallest, or the budget is
//! spent. A point is better when it improves on the best fold by fold, beyond what the
//! spread of the folds explains ([`improves`]); so the best point is never worse than
//! the start, the first point scored.

use super::space::{moved, Dimension, Point};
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

/// The compass search from `start` (whose losses are known), `seed` drawing the
/// order of the dimensions; `steps`, the first steps (each dimension's own by default).
pub(crate) fn compass(
    dims: &[Dimension],
    start: Point,
    start_losses: Vec<f64>,
    seed: u64,
    steps: Option<Vec<f64>>,
    objective: &mut dyn Objective,
) -> Result<Found> {
    let mut order = Order(seed);
    let mut best = (start.clone(), start_losses.clone());
    let mut memo = Memo(vec![(start, start_losses)]);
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
