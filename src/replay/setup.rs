//! What every step of a replay reads and none changes, made once with the replay: the
//! parameters, the sensors' observation models (SPEC §6), the time window (SPEC §4),
//! and two choices of how to compute (plain likelihoods, prefetching).

use crate::channel::Channel;
use crate::demonstration::DemoStore;
use crate::error::Result;
use crate::model::Model;
use crate::observation::SensorModel;
use crate::params::Params;
use crate::window::TimeWindow;

/// The constants a step needs, shared by every block.
#[derive(Clone, Debug)]
pub(super) struct Setup {
    pub(super) params: Params,
    pub(super) sensor_channels: Vec<Channel>,
    pub(super) sensors: Vec<SensorModel>,
    pub(super) window: TimeWindow,
    /// Bounds of every sensor's factor when likelihoods can be multiplied in plain
    /// arithmetic (see [`plain_bounds`]); `None` when they need the scaled form.
    pub(super) plain: Option<Vec<(f64, f64)>>,
    /// Whether a step asks for the next demonstration's data ahead (see [`PREFETCH_ABOVE`]).
    pub(super) prefetch: bool,
}

/// Bytes a step may read (recorded values, commands and cells) above which it asks for
/// the next demonstration's data ahead of use. Below, the data stays in the caches
/// between steps and the requests only cost time (2 % of a 120×300×7 step).
pub(super) const PREFETCH_ABOVE: usize = 8 << 20;

impl Setup {
    /// The setup of a replay of `model`, whose demonstrations are `store`; fails on
    /// parameters that give no time window.
    pub(super) fn new(model: &Model, store: &DemoStore) -> Result<Setup> {
        let params = model.params().clone();
        let window = TimeWindow::new(params.theta_tau, params.oversampling, params.window_cut)?;
        let sensor_channels: Vec<Channel> = model.sensor_channels().into_iter().cloned().collect();
        let sensors: Vec<SensorModel> = sensor_channels
            .iter()
            .map(|c| SensorModel {
                model: params.observation_model,
                sigma: c.sigma.expect("sensor channels are validated"),
                scale: params.normalization.affine(c).0,
                alpha: params.alpha,
                epsilon: params.obs_epsilon,
                range: params.normalization.range(c),
                weight: c.weight,
            })
            .collect();
        let prefetch = (store.total_samples)
            .saturating_mul(store.sensor_count + store.motor_count + params.oversampling)
            .saturating_mul(std::mem::size_of::<f64>())
            > PREFETCH_ABOVE;
        Ok(Setup {
            params,
            sensor_channels,
            plain: plain_bounds(&sensors),
            sensors,
            window,
            prefetch,
        })
    }
}

/// Per-sensor factor bounds if the likelihood, a product of one factor per sensor with
/// a reading, stays within [2^−1000, 2^1000] whatever the readings (and weights are 0
/// or 1): then it is multiplied in plain arithmetic, with the same bits as the scaled
/// form (scaling by a power of two is exact).
fn plain_bounds(sensors: &[SensorModel]) -> Option<Vec<(f64, f64)>> {
    let used = sensors.iter().filter(|s| s.weight != 0.0);
    if used.clone().any(|s| s.weight != 1.0) {
        return None;
    }
    let bounds: Vec<(f64, f64)> = sensors.iter().map(SensorModel::factor_bounds).collect();
    let (mut ln_lo, mut ln_hi) = (0.0, 0.0);
    for (sensor, &(lo, hi)) in sensors.iter().zip(&bounds) {
        if sensor.weight != 0.0 {
            // any subset of the sensors may have a reading
            ln_lo += lo.min(1.0).ln();
            ln_hi += hi.max(1.0).ln();
        }
    }
    // each factor within the range the scaled form multiplies directly, too
    let direct = bounds.iter().all(|&(lo, hi)| lo >= 1e-300 && hi <= 1e300);
    let limit = 1000.0 * std::f64::consts::LN_2;
    (direct && ln_lo > -limit && ln_hi < limit).then_some(bounds)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_that_can_leave_the_range_of_f64_take_the_scaled_form() {
        let sensor = |alpha: f64, epsilon: f64, weight: f64| SensorModel {
            model: crate::params::ObservationModel::Gaussian,
            sigma: 0.1,
            scale: 1.0,
            alpha,
            epsilon,
            range: 2.0,
            weight,
        };
        assert!(plain_bounds(&vec![sensor(0.01, 1e-150, 1.0); 8]).is_some());
        assert!(plain_bounds(&[sensor(0.01, 1e-150, 0.0), sensor(0.01, 1e-150, 1.0)]).is_some());
        // α = 0: a factor can be as small as ε
        assert!(plain_bounds(&vec![sensor(0.0, 1e-150, 1.0); 3]).is_none());
        // a weight other than 0 or 1
        assert!(plain_bounds(&[sensor(0.01, 1e-150, 0.5)]).is_none());
        // many sensors whose smallest factors multiply below 2^−1000
        assert!(plain_bounds(&vec![sensor(1e-30, 0.0, 1.0); 12]).is_none());
    }
}
