//! The per-block passes of a step. The demonstrations are split into a few contiguous
//! blocks that own their cells and step buffers, so that the blocks can be updated in
//! parallel without sharing anything. A step makes two passes over every block: the
//! first reads the cells (likelihoods, SPEC §6, and Σ p · like), the second writes them
//! (normalisation, the sums of the end test and the command, and the prediction).

use super::kernels::{add_commands, relative_to_likeliest, sum4, weigh_cells, Plain, Scaled};
use super::setup::Setup;
use crate::demonstration::DemoStore;
use crate::error::{Error, Result};
use crate::observation::{Buffers, SensorModel};
use crate::tally::{tally, Work};
use crate::window::TimeWindow;
use std::ops::Range;

/// Consecutive demonstrations with their cells and step buffers.
#[derive(Clone, Debug)]
pub(super) struct Block {
    /// Demonstrations of this block (indices into the store).
    pub(super) demos: Range<usize>,
    /// p(i, c) of these demonstrations, one after the other.
    pub(super) cells: Vec<f64>,
    /// Start of each demonstration in `cells`, plus the end.
    pub(super) cell_start: Vec<usize>,
    /// like(t) / 2^reference_i of every sample of these demonstrations.
    relative: Vec<f64>,
    /// Start of each demonstration in `relative`, plus the end.
    sample_start: Vec<usize>,
    /// Samples [lo, hi) of each demonstration outside which every cell is exactly 0
    /// (SPEC §4: mass only moves forward, at most W − 1 cells a step). Zero cells stay
    /// zero whatever the likelihood, so the steps skip them: exact, and most of the
    /// cells of a replay that is tracking well.
    pub(super) band: Vec<(usize, usize)>,
    /// Degenerate segments of each (demonstration, sensor), flattened.
    degenerate: Vec<u32>,
    degenerate_start: Vec<usize>,
    // Per demonstration, results of the last pass.
    /// Σ_c p · like / 2^reference (the unnormalised mass, scaled).
    pub(super) sum: Vec<f64>,
    /// The power of two that `sum` and `relative` are relative to.
    pub(super) reference: Vec<i64>,
    /// Factor applied to the cells of each demonstration (jump / total, scaled).
    pub(super) factor: Vec<(f64, f64)>,
    /// The mass each demonstration must have after the update.
    pub(super) target: Vec<f64>,
    /// Σ_c p after normalisation, mass in the end samples, and Σ_c p · v.
    pub(super) mass: Vec<f64>,
    pub(super) end: Vec<f64>,
    pub(super) command: Vec<f64>,
    // Scratch of one demonstration.
    values: Vec<f64>,
    segments: Vec<f64>,
    mantissa: Vec<f64>,
    exponent: Vec<i64>,
}

/// The samples of one demonstration that a pass weighs: its band `lo..hi` (every other
/// cell is 0), and the run `from..to` of the recorded samples that bound the band's
/// segments (one more on either side, within the demonstration).
#[derive(Clone, Copy)]
struct Run {
    lo: usize,
    hi: usize,
    from: usize,
    to: usize,
}

impl Run {
    /// The band's samples, counted from the start of the run.
    fn band(self) -> Range<usize> {
        self.lo - self.from..self.hi - self.from
    }
}

/// `len` copies of `value` for `what`, or an error naming it if the memory cannot be had.
pub(super) fn filled<T: Clone>(len: usize, value: T, what: &str) -> Result<Vec<T>> {
    let mut out = Vec::new();
    out.try_reserve_exact(len).map_err(|_| {
        Error::invalid(format!(
            "cannot allocate {len} values of {} bytes for the replay's {what}; lower \
             'oversampling' or use fewer demonstrations",
            std::mem::size_of::<T>()
        ))
    })?;
    out.resize(len, value);
    Ok(out)
}

/// Pushes `value` onto `list` (growing it fallibly), for the replay's `what`.
fn push<T>(list: &mut Vec<T>, value: T, what: &str) -> Result<()> {
    if list.len() == list.capacity() {
        list.try_reserve(1).map_err(|_| {
            Error::invalid(format!(
                "cannot allocate {} values of {} bytes for the replay's {what}",
                list.len() + 1,
                std::mem::size_of::<T>()
            ))
        })?;
    }
    list.push(value);
    Ok(())
}

/// Splits the demonstrations into contiguous blocks of about equal size: one block for
/// one thread, four per thread otherwise (so uneven blocks still share out well).
pub(super) fn split_blocks(store: &DemoStore, threads: usize) -> Vec<Range<usize>> {
    let n = store.demos.len();
    let count = if threads <= 1 {
        1
    } else {
        (threads * 16).min(n)
    };
    let total = store.total_samples.max(1);
    let mut blocks = Vec::with_capacity(count);
    let mut start = 0;
    let mut samples = 0;
    for (i, demo) in store.demos.iter().enumerate() {
        samples += demo.samples;
        let target = total * (blocks.len() + 1) / count;
        if (samples >= target && blocks.len() + 1 < count) || i + 1 == n {
            blocks.push(start..i + 1);
            start = i + 1;
        }
    }
    blocks
}

impl Block {
    /// The block of `demos`; an allocation that fails is an error, not an abort.
    pub(super) fn new(
        store: &DemoStore,
        demos: Range<usize>,
        sensors: &[SensorModel],
        cr: usize,
    ) -> Result<Block> {
        let count = demos.len();
        let runs = count.saturating_mul(sensors.len());
        let mut cell_start = filled(count + 1, 0, "cell offsets")?;
        let mut sample_start = filled(count + 1, 0, "sample offsets")?;
        let mut degenerate = Vec::new();
        let mut degenerate_start = Vec::new();
        degenerate_start
            .try_reserve_exact(runs.saturating_add(1))
            .map_err(|_| {
                Error::invalid(format!(
                    "cannot allocate {runs} offsets of degenerate segments for the replay"
                ))
            })?;
        degenerate_start.push(0);
        let mut longest = 0;
        for (j, i) in demos.clone().enumerate() {
            let samples = store.demos[i].samples;
            longest = longest.max(samples);
            cell_start[j + 1] = cell_start[j] + samples * cr;
            sample_start[j + 1] = sample_start[j] + samples;
            for (k, sensor) in sensors.iter().enumerate() {
                for t in sensor.degenerate_segments_in(store.sensor(i, k)) {
                    push(&mut degenerate, t, "degenerate segments")?;
                }
                degenerate_start.push(degenerate.len());
            }
        }
        let m = store.motor_count;
        let (cells, samples) = (cell_start[count], sample_start[count]);
        Ok(Block {
            cells: filled(cells, 0.0, "latent cells")?,
            relative: filled(samples, 0.0, "likelihoods")?,
            cell_start,
            sample_start,
            band: filled(count, (0, 1), "bands")?,
            degenerate,
            degenerate_start,
            sum: filled(count, 0.0, "sums")?,
            reference: filled(count, 0, "powers of two")?,
            factor: filled(count, (0.0, 1.0), "factors")?,
            target: filled(count, 0.0, "masses")?,
            mass: filled(count, 0.0, "masses")?,
            end: filled(count, 0.0, "end masses")?,
            command: filled(count.saturating_mul(m), 0.0, "commands")?,
            values: filled(longest, 0.0, "scratch")?,
            segments: filled(longest, 0.0, "scratch")?,
            mantissa: filled(longest, 0.0, "scratch")?,
            exponent: filled(longest, 0, "scratch")?,
            demos,
        })
    }

    /// Bytes of the block's cells and buffers (what each holds room for).
    pub(super) fn bytes(&self) -> usize {
        fn held<T>(list: &Vec<T>) -> usize {
            list.capacity() * std::mem::size_of::<T>()
        }
        held(&self.cells)
            + held(&self.cell_start)
            + held(&self.relative)
            + held(&self.sample_start)
            + held(&self.band)
            + held(&self.degenerate)
            + held(&self.degenerate_start)
            + held(&self.sum)
            + held(&self.reference)
            + held(&self.factor)
            + held(&self.target)
            + held(&self.mass)
            + held(&self.end)
            + held(&self.command)
            + held(&self.values)
            + held(&self.segments)
            + held(&self.mantissa)
            + held(&self.exponent)
    }

    /// The samples demonstration `j` of the block weighs in a step; `None` when it has
    /// no mass.
    #[inline(always)]
    fn run(&self, store: &DemoStore, j: usize) -> Option<Run> {
        let (lo, hi) = self.band[j];
        if lo >= hi {
            return None;
        }
        let samples = store.demos[self.demos.start + j].samples;
        Some(Run {
            lo,
            hi,
            from: lo.saturating_sub(1),
            to: (hi + 1).min(samples),
        })
    }

    /// Pass 1 for every demonstration of the block: like_i(t) (SPEC §6) relative to a
    /// power of two into `relative`, and Σ_c p(i, c) · like_i(c / C_r) into `sum`.
    pub(super) fn observe(&mut self, store: &DemoStore, setup: &Setup, reading: &[Option<f64>]) {
        #[inline(always)]
        fn run<const FUSED: bool>(
            b: &mut Block,
            store: &DemoStore,
            setup: &Setup,
            reading: &[Option<f64>],
        ) {
            b.observe_with::<FUSED>(store, setup, reading)
        }
        crate::special::with_simd!(run;
            b: &mut Block = self,
            store: &DemoStore = store,
            setup: &Setup = setup,
            reading: &[Option<f64>] = reading)
    }

    #[inline(always)]
    fn observe_with<const FUSED: bool>(
        &mut self,
        store: &DemoStore,
        setup: &Setup,
        reading: &[Option<f64>],
    ) {
        let cr = setup.params.oversampling;
        for j in 0..self.demos.len() {
            if setup.prefetch && j + 1 < self.demos.len() {
                self.prefetch(store, j + 1, cr);
            }
            let Some(run) = self.run(store, j) else {
                (self.sum[j], self.reference[j]) = (0.0, 0); // no mass: nothing to weigh
                continue;
            };
            // like(t) for t in the band; the samples on either side bound its segments.
            let plain = match &setup.plain {
                Some(bounds) => {
                    self.plain_likelihoods::<FUSED>(j, run, store, setup, reading, bounds)
                }
                None => false,
            };
            if !plain {
                self.scaled_likelihoods::<FUSED>(j, run, store, setup, reading);
            }
            let start = self.cell_start[j];
            let cells = &self.cells[start + run.lo * cr..start + run.hi * cr];
            let start = self.sample_start[j];
            let relative = &mut self.relative[start + run.lo..start + run.hi];
            (self.sum[j], self.reference[j]) = if plain {
                let like = Plain(&self.mantissa[run.band()]);
                relative_to_likeliest(like, cells, cr, relative)
            } else {
                let like = Scaled {
                    mantissa: &self.mantissa[run.band()],
                    exponent: &self.exponent[run.band()],
                };
                relative_to_likeliest(like, cells, cr, relative)
            };
        }
    }

    /// like(t) of the samples of `run` of demonstration `j` of the block as
    /// `mantissa[t] · 2^exponent[t]` (t counted from the start of the run).
    #[inline(always)]
    fn scaled_likelihoods<const FUSED: bool>(
        &mut self,
        j: usize,
        run: Run,
        store: &DemoStore,
        setup: &Setup,
        reading: &[Option<f64>],
    ) {
        let (from, to) = (run.from, run.to);
        let (mantissa, exponent) = (
            &mut self.mantissa[..to - from],
            &mut self.exponent[..to - from],
        );
        mantissa.fill(1.0);
        exponent.fill(0);
        let i = self.demos.start + j;
        let degenerate = (&self.degenerate[..], &self.degenerate_start[..]);
        for (_, sensor, z, recorded, degenerate) in
            observed_sensors(setup, store, reading, degenerate, (i, j), (from, to))
        {
            let buffers = Buffers {
                factors: &mut self.values,
                segments: &mut self.segments,
                mantissa,
                exponent,
            };
            sensor.multiply_with::<FUSED>(recorded, z, degenerate, from, buffers);
        }
    }

    /// like(t) of the samples of `run` as [`Block::scaled_likelihoods`], in plain
    /// arithmetic into `mantissa` (every factor within `bounds`, so every product is a
    /// normal number). Returns false, having changed nothing that the scaled form does
    /// not overwrite, if a factor fell outside.
    #[inline(always)]
    fn plain_likelihoods<const FUSED: bool>(
        &mut self,
        j: usize,
        run: Run,
        store: &DemoStore,
        setup: &Setup,
        reading: &[Option<f64>],
        bounds: &[(f64, f64)],
    ) -> bool {
        let (from, to) = (run.from, run.to);
        let like = &mut self.mantissa[..to - from];
        like.fill(1.0);
        let i = self.demos.start + j;
        let degenerate = (&self.degenerate[..], &self.degenerate_start[..]);
        for (k, sensor, z, recorded, degenerate) in
            observed_sensors(setup, store, reading, degenerate, (i, j), (from, to))
        {
            let inside = sensor.multiply_plain::<FUSED>(
                recorded,
                z,
                degenerate,
                from,
                bounds[k],
                &mut self.values,
                &mut self.segments,
                like,
            );
            if !inside {
                return false;
            }
        }
        true
    }

    /// Asks for the start of the data that observing demonstration `j` reads (each
    /// sensor's recorded values in its band, and its cells), so that the memory's
    /// latency is not paid at the start of every run: large sets do not fit in cache.
    #[inline(always)]
    fn prefetch(&self, store: &DemoStore, j: usize, cr: usize) {
        let Some(Run { lo, hi, from, to }) = self.run(store, j) else {
            return;
        };
        let i = self.demos.start + j;
        for k in 0..store.sensor_count {
            let run = &store.sensor(i, k)[from..to];
            // every 64-byte line of the run
            (0..run.len())
                .step_by(8)
                .for_each(|t| prefetch_line(&run[t]));
        }
        let cells = &self.cells[self.cell_start[j] + lo * cr..self.cell_start[j] + hi * cr];
        (0..cells.len())
            .step_by(8)
            .for_each(|c| prefetch_line(&cells[c]));
    }

    /// Asks for what weighing demonstration `j` reads: its cells (with the cells the
    /// prediction can reach), likelihoods and recorded commands in its band.
    #[inline(always)]
    fn prefetch_weighing(&self, store: &DemoStore, j: usize, cr: usize) {
        let (lo, hi) = self.band[j];
        if lo >= hi {
            return;
        }
        let i = self.demos.start + j;
        let m = store.motor_count;
        let cells = &self.cells[self.cell_start[j] + lo * cr..self.cell_start[j + 1]];
        let cells = &cells[..cells.len().min((hi - lo) * cr + 8)];
        let relative = &self.relative[self.sample_start[j] + lo..self.sample_start[j] + hi];
        let motors = &store.motors(i)[lo * m..hi * m];
        for run in [cells, relative, motors] {
            (0..run.len())
                .step_by(8)
                .for_each(|t| prefetch_line(&run[t]));
        }
    }

    /// Pass 2: p ← p · like · factor for every cell; mass, end mass and Σ p·v per
    /// demonstration (SPEC §7 steps 1–3); then the prediction (step 4) if asked.
    pub(super) fn normalise(&mut self, store: &DemoStore, setup: &Setup, then_predict: bool) {
        // FUSED is unused here: the pass has no multiply-adds to fuse, only wider vectors.
        #[inline(always)]
        fn run<const FUSED: bool>(
            b: &mut Block,
            store: &DemoStore,
            setup: &Setup,
            then_predict: bool,
        ) {
            b.normalise_with(store, setup, then_predict)
        }
        crate::special::with_simd!(run;
            b: &mut Block = self,
            store: &DemoStore = store,
            setup: &Setup = setup,
            then_predict: bool = then_predict)
    }

    #[inline(always)]
    fn normalise_with(&mut self, store: &DemoStore, setup: &Setup, then_predict: bool) {
        let params = &setup.params;
        let cr = params.oversampling;
        let m = store.motor_count;
        for j in 0..self.demos.len() {
            if setup.prefetch && j + 1 < self.demos.len() {
                self.prefetch_weighing(store, j + 1, cr);
            }
            let i = self.demos.start + j;
            let samples = store.demos[i].samples;
            let command = &mut self.command[j * m..(j + 1) * m];
            command.fill(0.0);
            let (lo, hi) = self.band[j];
            let all = &mut self.cells[self.cell_start[j]..self.cell_start[j + 1]];
            let cells = &mut all[lo * cr..hi * cr];
            let relative = &self.relative[self.sample_start[j] + lo..self.sample_start[j] + hi];
            let (first, second) = self.factor[j];
            let end_from = samples - params.end_steps.min(samples);
            // q_t, the mass of each sample after the update
            tally(Work::Sample, hi - lo);
            let q = &mut self.values[..hi - lo];
            match cr {
                // the common oversamplings with a known count of cells per sample
                1 => weigh_cells(cells, relative, first, second, 1, q),
                2 => weigh_cells(cells, relative, first, second, 2, q),
                3 => weigh_cells(cells, relative, first, second, 3, q),
                4 => weigh_cells(cells, relative, first, second, 4, q),
                _ => weigh_cells(cells, relative, first, second, cr, q),
            }
            let mut mass = sum4(q);
            let mut end = sum4(&q[end_from.clamp(lo, hi) - lo..]);
            add_commands(q, &store.motors(i)[lo * m..hi * m], m, lo, command);
            // The band shrinks to the samples that still have mass.
            let lowest = q
                .iter()
                .position(|&q| q > 0.0)
                .map_or(usize::MAX, |t| lo + t);
            let highest = q.iter().rposition(|&q| q > 0.0).map_or(0, |t| lo + t + 1);
            let target = self.target[j];
            if (mass - target).abs() > 1e-13 * target && mass > 0.0 {
                // Cells that were subnormal carry few significant bits: their scaled sum can
                // miss the mass they must have by more than rounding. Rescale (rare).
                let fix = target / mass;
                tally(Work::Rescale, cells.len());
                cells.iter_mut().for_each(|p| *p *= fix);
                command.iter_mut().for_each(|u| *u *= fix);
                (mass, end) = (target, end * fix);
            }
            self.mass[j] = mass;
            self.end[j] = end;
            self.band[j] = if lowest < highest {
                (lowest, highest)
            } else {
                (0, 0)
            };
            if then_predict {
                predict_band(&setup.window, all, &mut self.band[j], cr);
            }
        }
    }

    /// SPEC §7 step 4 alone on every demonstration of the block.
    pub(super) fn predict_all(&mut self, setup: &Setup) {
        let cr = setup.params.oversampling;
        for j in 0..self.demos.len() {
            let cells = &mut self.cells[self.cell_start[j]..self.cell_start[j + 1]];
            predict_band(&setup.window, cells, &mut self.band[j], cr);
        }
    }
}

/// SPEC §4 on the cells of one demonstration whose mass lies in the samples `band`,
/// which then grows by the W − 1 cells the mass can move.
fn predict_band(window: &TimeWindow, cells: &mut [f64], band: &mut (usize, usize), cr: usize) {
    let (lo, hi) = *band;
    if lo >= hi {
        return;
    }
    // No mass reaches beyond cell hi·C_r − 1 + (W − 1): predicting on the cells up to
    // there (or to the end, where mass piles up) is predicting on all of them.
    let to = (hi * cr + window.len() - 1).min(cells.len());
    window.predict(&mut cells[lo * cr..to], &mut []);
    band.1 = to.div_ceil(cr);
}

/// The sensors that weigh on the likelihood of samples `from..to` of demonstration `i`
/// (the block's `j`-th): each one's index, model, live reading, recorded values in the run and
/// degenerate segments in it (`degenerate` and its per-sensor starts). A missing reading
/// or a weight of 0 contributes no factor, so those sensors are left out.
fn observed_sensors<'a>(
    setup: &'a Setup,
    store: &'a DemoStore,
    reading: &'a [Option<f64>],
    (degenerate, starts): (&'a [u32], &'a [usize]),
    (i, j): (usize, usize),
    (from, to): (usize, usize),
) -> impl Iterator<Item = (usize, &'a SensorModel, f64, &'a [f64], &'a [u32])> + 'a {
    let ns = setup.sensors.len();
    setup
        .sensors
        .iter()
        .enumerate()
        .filter_map(move |(k, sensor)| {
            let z = reading[k].filter(|_| sensor.weight != 0.0)?;
            let recorded = &store.sensor(i, k)[from..to];
            let degenerate = degenerate_in(degenerate, starts, j * ns + k, from, to);
            Some((k, sensor, z, recorded, degenerate))
        })
}

/// The degenerate segments t → t + 1 of (demonstration, sensor) `d` of a block that lie
/// inside the run of samples `from..to` (from ≤ t and t + 1 < to).
fn degenerate_in<'a>(
    degenerate: &'a [u32],
    start: &[usize],
    d: usize,
    from: usize,
    to: usize,
) -> &'a [u32] {
    let all = &degenerate[start[d]..start[d + 1]];
    let a = all.partition_point(|&t| (t as usize) < from);
    let b = all.partition_point(|&t| (t as usize) + 1 < to);
    &all[a..b]
}

/// Asks the processor to bring the 64-byte line holding `value` into cache (a hint: it
/// reads nothing and cannot fault; nothing on other processors).
#[inline(always)]
fn prefetch_line(value: &f64) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: `_mm_prefetch` is SSE, in every x86-64 processor; a prefetch has no effect
    // on memory or on the program's results.
    unsafe {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        _mm_prefetch::<_MM_HINT_T0>((value as *const f64).cast());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = value;
}
