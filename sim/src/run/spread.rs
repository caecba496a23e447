//! A diagnosis: test starts spread further than the task's own.

use crate::run::streams::{stream_rng, Stream};
use crate::tasks::Setup;
use anyhow::{anyhow, Result};

/// Moves each setup's nominal start along the corridor (x) and turns it, by
/// Gaussian amounts of standard deviation `along` (cm) and `heading` (rad),
/// drawn from stream (seed, Spread, k) for setup k. A diagnostic: it puts a
/// task's start where an earlier part of a longer task may leave the robot
/// (e.g. go-to-room from where the look of the complex task ends).
pub fn spread_starts(setups: &mut [Setup], along: f64, heading: f64, seed: u64) -> Result<()> {
    let normal = |sd: f64| {
        rand_distr::Normal::new(0.0, sd)
            .map_err(|_| anyhow!("a start spread must be finite and ≥ 0, not {sd}"))
    };
    let (dx, dh) = (normal(along)?, normal(heading)?);
    for (k, s) in setups.iter_mut().enumerate() {
        let mut rng = stream_rng(seed, Stream::Spread, k as u64);
        s.x += rand_distr::Distribution::sample(&dx, &mut rng);
        s.heading =
            crate::robot::wrap_angle(s.heading + rand_distr::Distribution::sample(&dh, &mut rng));
    }
    Ok(())
}
