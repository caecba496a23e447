//! Counts of the work a step does, by kind, kept in test builds only: the cost model of
//! a step ([`crate::replay::StepCost`]) is checked against them. Elsewhere [`tally`]
//! compiles to nothing.

/// A kind of work of a step, as the kernels count it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(not(test), allow(dead_code))]
pub(crate) enum Work {
    /// G(u) of one recorded value: erf (Gaussian) or atan (Cauchy), SPEC §6.
    Erf,
    /// One sensor's run of samples in one demonstration: what a pass does per sensor and
    /// demonstration whatever the run's length (the degenerate segments, the slices).
    Run,
    /// factor_k(t) of one recorded value from its segments (SPEC §6), multiplied in.
    Factor,
    /// One factor multiplied into a likelihood kept as mantissa × 2^exponent.
    Scaled,
    /// One factor raised to a weight other than 1, in log space.
    Weighted,
    /// One factor outside the range of plain arithmetic, evaluated in log space.
    LogSpace,
    /// One sample of a band weighed: its likelihood relative to the likeliest, q_t, the
    /// sums of mass and end mass.
    Sample,
    /// One latent cell multiplied by its likelihood and factor (SPEC §7 step 1).
    Cell,
    /// One latent cell weighed again after a rescale (rare).
    Rescale,
    /// One multiply-add of the prediction (SPEC §4).
    Predict,
    /// One command value added in: q_t · v_t[u], or a demonstration's share (SPEC §7.3).
    Command,
    /// One demonstration combined between the passes (SPEC §5, §7 step 1).
    Demo,
}

#[cfg(test)]
const KINDS: usize = Work::Demo as usize + 1;

#[cfg(test)]
thread_local! {
    static COUNTS: [std::cell::Cell<u64>; KINDS] = const {
        [const { std::cell::Cell::new(0) }; KINDS]
    };
}

/// Counts `n` units of `work` on this thread (test builds only).
#[inline(always)]
pub(crate) fn tally(work: Work, n: usize) {
    #[cfg(test)]
    COUNTS.with(|c| c[work as usize].set(c[work as usize].get() + n as u64));
    #[cfg(not(test))]
    let _ = (work, n);
}

/// The counts of this thread since the last call, by [`Work`] kind, and zeroes them.
#[cfg(test)]
pub(crate) fn take() -> [u64; KINDS] {
    COUNTS.with(|c| std::array::from_fn(|k| c[k].replace(0)))
}
