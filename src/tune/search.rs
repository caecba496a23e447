//! The search (SPEC §14.3): a compass search on log scales. From the best point so
//! far, each dimension in turn (in an order drawn from the seed at every sweep) is
//! tried one step up and one step down; a better point is taken at once and the same
//! move tried again from it. A sweep that finds nothing better halves every step; the
//! search ends when every step is below its dimension's smallest, or the budget is
//! spent. The best point is never worse than the start: the start is the first point
//! scored, and a point replaces the best only if it scores strictly lower.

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

/// What scores a point (lower is better): `Ok(Err(stop))` once the budget has run
/// out, the point not scored.
pub(crate) trait Objective {
    fn score(&mut self, point: &Point) -> Result<Result<f64, Stop>>;
}

/// The best point found, and why the search ended.
pub(crate) struct Found {
    pub point: Point,
    pub stop: Stop,
}

/// Points already scored, with their scores (a point is never scored twice).
struct Memo(Vec<(Point, f64)>);

impl Memo {
    fn get(&self, point: &Point) -> Option<f64> {
        self.0.iter().find(|(p, _)| same(p, point)).map(|&(_, s)| s)
    }
}

fn same(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// The compass search from `start` (already scored `start_score`), `seed` drawing the
/// order of the dimensions; `steps`, the first steps (each dimension's own by default).
pub(crate) fn compass(
    dims: &[Dimension],
    start: Point,
    start_score: f64,
    seed: u64,
    steps: Option<Vec<f64>>,
    objective: &mut dyn Objective,
) -> Result<Found> {
    let mut order = Order(seed);
    let mut best = (start.clone(), start_score);
    let mut memo = Memo(vec![(start, start_score)]);
    let mut steps = steps.unwrap_or_else(|| dims.iter().map(|d| d.first_step).collect());
    // The score of `point`, from the memo or the objective; None: the budget is spent.
    let mut score = |point: &Point, memo: &mut Memo| -> Result<Result<f64, Stop>> {
        if let Some(s) = memo.get(point) {
            return Ok(Ok(s));
        }
        let s = objective.score(point)?;
        if let Ok(s) = s {
            memo.0.push((point.clone(), s));
        }
        Ok(s)
    };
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
                    let s = match score(&candidate, &mut memo)? {
                        Ok(s) => s,
                        Err(stop) => {
                            return Ok(Found {
                                point: best.0,
                                stop,
                            })
                        }
                    };
                    if s < best.1 {
                        best = (candidate, s);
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
