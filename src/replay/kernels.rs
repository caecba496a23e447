//! The numeric kernels of a step: loops over one demonstration's samples and cells,
//! each with the sum or product it computes. Their operations and their order are
//! part of the results: the sums are split into a fixed number of partial sums,
//! combined in a fixed order, so that the bits do not depend on where a run starts.

use crate::observation::pow2_nonpositive;
use crate::tally::{tally, Work};

/// Below this ratio of Σ p·like to the demonstration's mass, its likelihoods are
/// rescaled against the samples that carry mass (see [`relative_to_likeliest`]).
const RESCALE_RATIO: f64 = 1e-270;

/// like_i(t) of a run of samples (SPEC §6), in one of the two forms a pass computes.
pub(super) trait Likelihoods {
    /// The power of two of the largest positive likelihood of the samples that `keep`
    /// accepts (0 if none is positive).
    fn largest_exponent_where(&self, keep: impl Fn(usize) -> bool) -> i64;
    /// [`Likelihoods::largest_exponent_where`] of every sample.
    fn largest_exponent(&self) -> i64;
    /// relative[t] = like(t) · 2^(−reference).
    fn scale(&self, reference: i64, relative: &mut [f64]);
}

/// Likelihoods in plain arithmetic: each a positive normal number, or 0.
pub(super) struct Plain<'a>(pub(super) &'a [f64]);

/// Likelihoods as mantissa[t] · 2^exponent[t], mantissa in [1, 2) or 0.
pub(super) struct Scaled<'a> {
    pub(super) mantissa: &'a [f64],
    pub(super) exponent: &'a [i64],
}

impl Likelihoods for Plain<'_> {
    /// The exponent of the largest value, read from its bits.
    fn largest_exponent_where(&self, keep: impl Fn(usize) -> bool) -> i64 {
        let mut largest = 0.0;
        for (t, &l) in self.0.iter().enumerate() {
            if l > largest && keep(t) {
                largest = l;
            }
        }
        if largest > 0.0 {
            ((largest.to_bits() >> 52) & 0x7ff) as i64 - 1023
        } else {
            0
        }
    }

    /// Four running maxima (one vector), so that the comparisons do not wait on one
    /// another; the maximum is exact, whatever the order.
    fn largest_exponent(&self) -> i64 {
        let mut largest = [0.0f64; 4];
        let mut fours = self.0.chunks_exact(4);
        for l in &mut fours {
            for (m, &l) in largest.iter_mut().zip(l) {
                *m = if l > *m { l } else { *m };
            }
        }
        for (m, &l) in largest.iter_mut().zip(fours.remainder()) {
            *m = if l > *m { l } else { *m };
        }
        Plain(&largest).largest_exponent_where(|_| true)
    }

    /// One rounding, as in the scaled form (|reference| ≤ 1000: 2^(−reference) is a
    /// normal number).
    fn scale(&self, reference: i64, relative: &mut [f64]) {
        let scale = f64::from_bits(((1023 - reference) as u64) << 52);
        for (r, &l) in relative.iter_mut().zip(self.0) {
            *r = l * scale;
        }
    }
}

impl Likelihoods for Scaled<'_> {
    /// The largest exponent among the non-zero mantissas.
    fn largest_exponent_where(&self, keep: impl Fn(usize) -> bool) -> i64 {
        let mut best = i64::MIN;
        for (t, (&m, &e)) in self.mantissa.iter().zip(self.exponent).enumerate() {
            if m > 0.0 && e > best && keep(t) {
                best = e;
            }
        }
        if best == i64::MIN {
            0
        } else {
            best
        }
    }

    /// As one vector loop.
    fn largest_exponent(&self) -> i64 {
        let best = self
            .mantissa
            .iter()
            .zip(self.exponent)
            .fold(i64::MIN, |best, (&m, &e)| {
                best.max(if m > 0.0 { e } else { i64::MIN })
            });
        if best == i64::MIN {
            0
        } else {
            best
        }
    }

    fn scale(&self, reference: i64, relative: &mut [f64]) {
        for ((r, &m), &e) in relative.iter_mut().zip(self.mantissa).zip(self.exponent) {
            *r = m * pow2_nonpositive((e - reference).min(0));
        }
    }
}

/// The likelihoods `like` of a run of samples whose cells are `cells` (`cr` each) into
/// `relative`, relative to a power of two: that of the likeliest sample (it gets a value
/// in [1, 2)) or, when the likeliest samples carry no mass, that of the likeliest among
/// those that do. Returns Σ_c p · relative and the power of two.
#[inline(always)]
pub(super) fn relative_to_likeliest(
    like: impl Likelihoods,
    cells: &[f64],
    cr: usize,
    relative: &mut [f64],
) -> (f64, i64) {
    let best = like.largest_exponent();
    let (sum, mass) = scale_and_sum(&like, best, relative, cells, cr);
    // (as a ratio: RESCALE_RATIO · mass underflows to 0 for a tiny mass)
    if mass > 0.0 && sum / mass < RESCALE_RATIO {
        // The likeliest samples carry no mass: scale against those that do.
        tally(Work::Rescale, cells.len());
        let with_mass = |t: usize| cells[t * cr..(t + 1) * cr].iter().any(|&p| p > 0.0);
        let reference = like.largest_exponent_where(with_mass);
        return (
            scale_and_sum(&like, reference, relative, cells, cr).0,
            reference,
        );
    }
    (sum, best)
}

/// relative[t] = like(t) · 2^(−reference); returns Σ_c p · relative and Σ_c p, summed
/// in one pass over the cells.
fn scale_and_sum(
    like: &impl Likelihoods,
    reference: i64,
    relative: &mut [f64],
    cells: &[f64],
    cr: usize,
) -> (f64, f64) {
    like.scale(reference, relative);
    weighted_sums(relative, cells, cr)
}

/// (Σ_t relative[t] · q_t, Σ_t q_t) with q_t the sum of sample t's `cr` cells, in four
/// interleaved partial sums (so the additions do not wait on one another), combined in
/// a fixed order.
#[inline(always)]
fn weighted_sums(relative: &[f64], cells: &[f64], cr: usize) -> (f64, f64) {
    #[inline(always)]
    fn sums(relative: &[f64], cells: &[f64], cr: usize) -> (f64, f64) {
        let (mut sum, mut mass) = ([0.0; 4], [0.0; 4]);
        let mut fours = relative.chunks_exact(4).zip(cells.chunks_exact(4 * cr));
        for (r, c) in &mut fours {
            for l in 0..4 {
                let q: f64 = c[l * cr..(l + 1) * cr].iter().sum();
                sum[l] += r[l] * q;
                mass[l] += q;
            }
        }
        let done = relative.len() / 4 * 4;
        for (&r, sample) in relative[done..]
            .iter()
            .zip(cells[done * cr..].chunks_exact(cr))
        {
            let q: f64 = sample.iter().sum();
            sum[0] += r * q;
            mass[0] += q;
        }
        let total = |v: [f64; 4]| (v[0] + v[1]) + (v[2] + v[3]);
        (total(sum), total(mass))
    }
    match cr {
        1 => sums(relative, cells, 1),
        2 => sums(relative, cells, 2),
        3 => sums(relative, cells, 3),
        4 => sums(relative, cells, 4),
        _ => sums(relative, cells, cr),
    }
}

/// p ← p · (like · first) · second for every cell of the samples of `cells` (`cr` cells
/// each), and q_t = Σ of the sample's cells after, into `q`. Inlined with a constant `cr`
/// where the caller has one, so the cells of a sample are one unrolled step.
#[inline(always)]
pub(super) fn weigh_cells(
    cells: &mut [f64],
    relative: &[f64],
    first: f64,
    second: f64,
    cr: usize,
    q: &mut [f64],
) {
    tally(Work::Cell, cells.len());
    for ((sample, &like), q) in cells.chunks_exact_mut(cr).zip(relative).zip(q) {
        let scale = like * first;
        let mut sum = 0.0;
        for p in sample.iter_mut() {
            *p = *p * scale * second;
            sum += *p;
        }
        *q = sum;
    }
}

/// Σ of `values` in four interleaved partial sums, combined in a fixed order.
#[inline(always)]
pub(super) fn sum4(values: &[f64]) -> f64 {
    let mut s = [0.0; 4];
    let mut fours = values.chunks_exact(4);
    for v in &mut fours {
        for l in 0..4 {
            s[l] += v[l];
        }
    }
    for &v in fours.remainder() {
        s[0] += v;
    }
    (s[0] + s[1]) + (s[2] + s[3])
}

/// out[u] += Σ_t q_t · v_t[u] (SPEC §7 step 3) over the samples `first ..` of `q`,
/// whose motor rows are `motors` (m values each): four samples at a time, in groups
/// aligned on multiples of four, samples outside the range counting as 0. Any range
/// that covers every sample with mass therefore gives the same bits (the fused step and
/// [`Replay::command_into`](super::Replay::command_into) agree exactly).
pub(super) fn add_commands(q: &[f64], motors: &[f64], m: usize, first: usize, out: &mut [f64]) {
    let n = q.len();
    tally(Work::Command, n * m);
    // samples before the first multiple of four: the end of a group
    let head = ((4 - first % 4) % 4).min(n);
    if head > 0 {
        add_partial_group(&q[..head], &motors[..head * m], m, first % 4, out);
    }
    let body = (n - head) / 4 * 4;
    let (q_body, v_body) = (&q[head..head + body], &motors[head * m..(head + body) * m]);
    for (q, v) in q_body.chunks_exact(4).zip(v_body.chunks_exact(4 * m)) {
        for (u, o) in out.iter_mut().enumerate() {
            *o += (q[0] * v[u] + q[1] * v[m + u]) + (q[2] * v[2 * m + u] + q[3] * v[3 * m + u]);
        }
    }
    if head + body < n {
        add_partial_group(&q[head + body..], &motors[(head + body) * m..], m, 0, out);
    }
}

/// [`add_commands`] for the samples of one group of four that lie in the range: they
/// are its lanes `lane ..`, the others count as 0.
fn add_partial_group(q: &[f64], motors: &[f64], m: usize, lane: usize, out: &mut [f64]) {
    let term = |l: usize, u: usize| {
        if (lane..lane + q.len()).contains(&l) {
            q[l - lane] * motors[(l - lane) * m + u]
        } else {
            0.0
        }
    };
    for (u, o) in out.iter_mut().enumerate() {
        *o += (term(0, u) + term(1, u)) + (term(2, u) + term(3, u));
    }
}

/// mantissa · 2^d as two factors whose product is the value and neither of which
/// overflows (for |mantissa| < 4 and d up to 2046).
pub(super) fn split_power(mantissa: f64, d: i64) -> (f64, f64) {
    if d <= 0 {
        (mantissa * pow2_nonpositive(d), 1.0)
    } else {
        let up = |k: i64| 1.0 / pow2_nonpositive(-k);
        let first = d.min(1000);
        (mantissa * up(first), up((d - first).min(1023)))
    }
}

/// Index of the largest value (the first of equals).
pub(super) fn argmax(values: impl Iterator<Item = f64>) -> usize {
    let mut best = (0, f64::NEG_INFINITY);
    for (i, v) in values.enumerate() {
        if v > best.1 {
            best = (i, v);
        }
    }
    best.0
}
