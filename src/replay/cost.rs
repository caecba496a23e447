//! What one step of a replay costs, term by term: the cost model that the cap
//! `max_step_work` bounds and that `btr check` prints.
//!
//! A step costs the most when every latent cell is live (a replay that has lost track:
//! no cell is exactly 0, so none is skipped). Each term counts one kind of work of that
//! step and weighs it by the time one unit takes on one core of the reference machine
//! (see [`NS`]), so that the sum, the step's *work*, is in nanoseconds there:
//!
//! | term | counts | where |
//! |---|---|---|
//! | `erf` (`atan`) | recorded values: samples × sensors | SPEC §6, G(u) of each value |
//! | `runs` | demonstrations × sensors | SPEC §6, what each sensor's run costs whatever its length |
//! | `factors` | recorded values | SPEC §6, seg, d_t, factor_k(t), the product |
//! | `scaled` | values of sensors on the scaled path | SPEC §6, mantissa × 2^exponent |
//! | `weighted` | values of sensors of weight ≠ 0, 1 | SPEC §6, factor^weight in log space |
//! | `samples` | samples | SPEC §7.1: like relative to the likeliest, q_t, masses |
//! | `cells` | latent cells | SPEC §7.1: Σ p·like, p ← p·like·factor |
//! | `prediction` | cells × W | SPEC §4, a multiply-add per weight and for the end |
//! | `command` | (samples + demonstrations) × motors | SPEC §7.3 |
//! | `demonstrations` | demonstrations | SPEC §5, §7.1: the jump and the normalisation |
//! | `step` | 1 | the reading, and the hand-over to each worker thread (2 passes) |
//!
//! and the terms of what a step may have to do again, which its work includes but the
//! estimate of a usual step leaves out: `log space` (factors out of the range of plain
//! arithmetic, possible only when α = ε = 0 let a factor reach 0), `fallback` (a factor
//! outside its bounds after rounding sends the plain likelihoods to the scaled form,
//! the sensors' values once more) and `rescale` (a demonstration whose likeliest
//! samples carry no mass, or whose cells were subnormal, is weighed a second time).

use super::setup::Setup;
use crate::demonstration::DemoStore;
use crate::error::{Error, Result};
use crate::limits::Limits;
use crate::params::ObservationModel;
use crate::tally::Work;

/// Nanoseconds one unit of each kind of work takes on one core of the reference
/// machine: the project's machine kind (2 cores of an AMD EPYC with AVX2 and FMA),
/// release build, fitted by `btr-dev bench --estimate` on replays with every cell live
/// (sets from 12×300×3 to 10,000×1,000×8, memory traffic included).
const NS: [(Work, f64); 12] = [
    (Work::Erf, 4.0),
    (Work::Run, 40.0),
    (Work::Factor, 2.5),
    (Work::Scaled, 1.0),
    (Work::Weighted, 25.0),
    (Work::LogSpace, 90.0),
    (Work::Sample, 1.0),
    (Work::Cell, 1.0),
    (Work::Rescale, 1.5),
    (Work::Predict, 0.3),
    (Work::Command, 0.6),
    (Work::Demo, 300.0),
];

/// G(u) of a Cauchy sensor: a scalar atan, not the vectorised erf.
const NS_ATAN: f64 = 16.0;
/// What a step costs whatever its size: reading the observation, the sums between the
/// passes.
const NS_STEP: f64 = 300.0;
/// Handing one pass to the worker threads and waiting for them (two passes a step).
const NS_HAND_OVER: f64 = 4_000.0;

fn ns(work: Work) -> f64 {
    NS.iter()
        .find(|(w, _)| *w == work)
        .map(|(_, ns)| *ns)
        .expect("every kind of work has a cost")
}

/// One term of a step's cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CostTerm {
    /// Its name ("erf", "cells", …; see the module documentation).
    pub name: &'static str,
    /// What it counts.
    pub counts: &'static str,
    /// How many units a step with every cell live does.
    pub count: u64,
    /// Nanoseconds one unit takes on one core of the reference machine.
    pub ns_each: f64,
    /// Whether every such step does it (true), or only a step that has to do some of
    /// its work again (false: in [`StepCost::work`], not in [`StepCost::estimate`]).
    pub always: bool,
    /// The kind of work the kernels count for it, if any (test builds).
    pub(crate) work: Option<Work>,
}

impl CostTerm {
    /// count × ns_each: this term's share of the work, in nanoseconds of one core.
    pub fn work(&self) -> f64 {
        self.count as f64 * self.ns_each
    }
}

/// The cost of one step of a replay, term by term (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct StepCost {
    terms: Vec<CostTerm>,
    threads: usize,
}

/// The shape of a replay that its cost follows.
struct Shape {
    demos: u64,
    samples: u64,
    motors: u64,
    cells: u64,
    window: u64,
}

impl StepCost {
    /// The cost of a step of a replay of `store` made with `setup` on `threads` threads.
    pub(super) fn of(store: &DemoStore, setup: &Setup, threads: usize) -> StepCost {
        let shape = Shape {
            demos: store.demos.len() as u64,
            samples: store.total_samples as u64,
            motors: store.motor_count as u64,
            cells: (store.total_samples as u64).saturating_mul(setup.params.oversampling as u64),
            window: setup.window.len() as u64,
        };
        let values = |keep: &dyn Fn(&crate::observation::SensorModel) -> bool| {
            let sensors = setup.sensors.iter().filter(|s| s.weight != 0.0 && keep(s));
            (sensors.count() as u64).saturating_mul(shape.samples)
        };
        let read = values(&|_| true);
        let weighing = setup.sensors.iter().filter(|s| s.weight != 0.0).count() as u64;
        let plain = setup.plain.is_some();
        let (g_name, g_ns) = match setup.params.observation_model {
            ObservationModel::Gaussian => ("erf", ns(Work::Erf)),
            ObservationModel::Cauchy => ("atan", NS_ATAN),
        };
        let scaled = if plain {
            0
        } else {
            values(&|s| s.weight == 1.0)
        };
        let weighted = values(&|s| s.weight != 1.0);
        let log_space = values(&|s| !s.factors_stay_direct());
        let term = |name, counts, count, work: Work, always| CostTerm {
            name,
            counts,
            count,
            ns_each: ns(work),
            always,
            work: Some(work),
        };
        let hand_overs = if threads > 1 { 2.0 } else { 0.0 };
        let terms = vec![
            CostTerm {
                name: g_name,
                counts: "recorded values (samples × sensors)",
                count: read,
                ns_each: g_ns,
                always: true,
                work: Some(Work::Erf),
            },
            term(
                "runs",
                "runs of samples: demonstrations × sensors",
                shape.demos.saturating_mul(weighing),
                Work::Run,
                true,
            ),
            term("factors", "recorded values", read, Work::Factor, true),
            term(
                "scaled",
                "values of sensors on the scaled path",
                scaled,
                Work::Scaled,
                true,
            ),
            term(
                "weighted",
                "values of sensors of weight other than 0 and 1",
                weighted,
                Work::Weighted,
                true,
            ),
            term("samples", "samples", shape.samples, Work::Sample, true),
            term("cells", "latent cells", shape.cells, Work::Cell, true),
            term(
                "prediction",
                "multiply-adds: cells × W (W − 1 weights, the end's sum)",
                shape.cells.saturating_mul(shape.window),
                Work::Predict,
                true,
            ),
            term(
                "command",
                "(samples + demonstrations) × motors",
                (shape.samples + shape.demos).saturating_mul(shape.motors),
                Work::Command,
                true,
            ),
            term(
                "demonstrations",
                "demonstrations",
                shape.demos,
                Work::Demo,
                true,
            ),
            CostTerm {
                name: "step",
                counts: "steps (the reading; two hand-overs to the worker threads)",
                count: 1,
                ns_each: NS_STEP + hand_overs * NS_HAND_OVER,
                always: true,
                work: None,
            },
            term(
                "log space",
                "values whose factor may leave the range of plain arithmetic",
                log_space,
                Work::LogSpace,
                false,
            ),
            CostTerm {
                name: "fallback",
                counts: "values weighed again in the scaled form after plain arithmetic",
                count: if plain { read } else { 0 },
                ns_each: g_ns + ns(Work::Factor) + ns(Work::Scaled),
                always: false,
                work: None,
            },
            term(
                "rescale",
                "cells weighed again (twice at most)",
                shape.cells.saturating_mul(2),
                Work::Rescale,
                false,
            ),
        ];
        StepCost { terms, threads }
    }

    /// Every term, in the order of the module documentation.
    pub fn terms(&self) -> &[CostTerm] {
        &self.terms
    }

    /// The term `name`, if there is one.
    pub fn term(&self, name: &str) -> Option<&CostTerm> {
        self.terms.iter().find(|t| t.name == name)
    }

    /// The work of a step at worst, every term included: nanoseconds of one core of the
    /// reference machine (saturating), the unit of `max_step_work`.
    pub fn work(&self) -> u64 {
        let total: f64 = self.terms.iter().map(CostTerm::work).sum();
        if total >= u64::MAX as f64 {
            u64::MAX
        } else {
            total.ceil() as u64
        }
    }

    /// The threads the replay steps on.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// The expected time of a step with every cell live, in seconds on the reference
    /// machine: the terms that every such step does, shared by the threads (a second
    /// thread adds 0.8 of one: measured 1.6–2 ×).
    pub fn estimate(&self) -> f64 {
        let always: f64 = self
            .terms
            .iter()
            .filter(|t| t.always)
            .map(CostTerm::work)
            .sum();
        let speedup = 1.0 + 0.8 * (self.threads.max(1) - 1) as f64;
        always / speedup * 1e-9
    }

    /// Refuses a step whose [`StepCost::work`] is above `limits.max_step_work`; the
    /// error names the cap, the replay's `shape` and the terms.
    pub fn check(&self, limits: &Limits, shape: &str) -> Result<()> {
        let work = self.work();
        if work > limits.max_step_work {
            return Err(Error::invalid(format!(
                "a replay of {shape} does {work} ns of work a step at worst (about {:.2} s on \
                 one core of the reference machine), more than the limit max_step_work = {} \
                 ({:.2} s): {}",
                work as f64 * 1e-9,
                limits.max_step_work,
                limits.max_step_work as f64 * 1e-9,
                self.breakdown()
            )));
        }
        Ok(())
    }

    /// The terms as `name count × ns = work` text, the largest first, for messages.
    pub fn breakdown(&self) -> String {
        let mut terms: Vec<&CostTerm> = self.terms.iter().filter(|t| t.count > 0).collect();
        terms.sort_by(|a, b| b.work().total_cmp(&a.work()));
        terms
            .iter()
            .map(|t| {
                format!(
                    "{} {} × {} ns{}",
                    t.name,
                    t.count,
                    t.ns_each,
                    if t.always { "" } else { " (at worst)" }
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    }
}

#[cfg(test)]
mod tests {
    use crate::tally::{take, Work};
    use crate::{Channel, Demonstration, Model, ObservationModel, Params};
    use proptest::prelude::*;

    /// What the kernels counted in one step of `model`'s replay with every cell live,
    /// reading `reading`, beside the model's cost of that step.
    fn counted(
        model: &Model,
        reading: &[f64],
    ) -> ([u64; Work::Demo as usize + 1], super::StepCost) {
        let cost = model.step_cost().unwrap();
        let mut replay = model.replay().unwrap();
        replay.lose_track();
        take();
        replay.step(reading).unwrap();
        (take(), cost)
    }

    fn count(cost: &super::StepCost, name: &str) -> u64 {
        cost.term(name).unwrap().count
    }

    /// A model of `lengths` demonstrations whose sensors are random walks in [0, 1].
    fn model(
        lengths: &[usize],
        weights: &[f64],
        motors: usize,
        params: Params,
        seed: u64,
    ) -> Model {
        let mut state = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut channels: Vec<Channel> = weights
            .iter()
            .enumerate()
            .map(|(k, &w)| Channel::sensor(&format!("s{k}"), 0.0, 1.0, 0.1).with_weight(w))
            .collect();
        channels.extend((0..motors).map(|m| Channel::motor(&format!("m{m}"), -1.0, 1.0)));
        let mut model = Model::new(channels, params).unwrap();
        for &len in lengths {
            let mut x = vec![0.5; weights.len()];
            let sensors = (0..len)
                .map(|_| {
                    for v in &mut x {
                        *v = (*v + 0.2 * (uniform() - 0.5)).clamp(0.0, 1.0);
                    }
                    x.clone()
                })
                .collect();
            let motors = (0..len)
                .map(|_| (0..motors).map(|_| uniform() * 2.0 - 1.0).collect())
                .collect();
            model.add_demo(Demonstration::new(sensors, motors)).unwrap();
        }
        model
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Every term the step always does is the work the kernels count in a step with
        /// every cell live, across shapes (demonstrations, lengths, sensors and their
        /// weights, motors, oversampling, window lengths, both noise models); the terms
        /// of work done again bound what they count.
        #[test]
        fn the_terms_are_the_work_of_a_step_with_every_cell_live(
            lengths in proptest::collection::vec(2usize..80, 1..6),
            weights in proptest::collection::vec(prop_oneof![Just(1.0), Just(0.0), Just(0.5)], 1..6),
            motors in 1usize..4,
            oversampling in 1usize..6,
            theta_tau in 0.05f64..1.2,
            cauchy in any::<bool>(),
            seed in any::<u64>(),
        ) {
            prop_assume!(weights.iter().any(|&w| w != 0.0));
            let params = Params {
                oversampling,
                theta_tau,
                observation_model: if cauchy { ObservationModel::Cauchy } else { ObservationModel::Gaussian },
                ..Params::default()
            };
            let model = model(&lengths, &weights, motors, params, seed);
            let reading: Vec<f64> = (0..weights.len()).map(|k| 0.3 + 0.1 * k as f64).collect();
            let (got, cost) = counted(&model, &reading);
            let erf = if cauchy { "atan" } else { "erf" };
            prop_assert_eq!(got[Work::Erf as usize], count(&cost, erf));
            prop_assert_eq!(got[Work::Factor as usize], count(&cost, "factors"));
            prop_assert_eq!(got[Work::Run as usize], count(&cost, "runs"));
            prop_assert_eq!(got[Work::Scaled as usize], count(&cost, "scaled"));
            prop_assert_eq!(got[Work::Weighted as usize], count(&cost, "weighted"));
            prop_assert_eq!(got[Work::Sample as usize], count(&cost, "samples"));
            prop_assert_eq!(got[Work::Cell as usize], count(&cost, "cells"));
            prop_assert_eq!(got[Work::Command as usize], count(&cost, "command"));
            prop_assert_eq!(got[Work::Demo as usize], count(&cost, "demonstrations"));
            // the prediction: W multiply-adds a cell at most, fewer at each start
            let window = model.replay().unwrap().window().len() as u64;
            let predicted = got[Work::Predict as usize];
            let cells = count(&cost, "cells");
            prop_assert!(predicted <= count(&cost, "prediction"));
            prop_assert!(predicted + lengths.len() as u64 * window * window >= cells * (window - 1));
            prop_assert!(got[Work::LogSpace as usize] <= count(&cost, "log space"));
            prop_assert!(got[Work::Rescale as usize] <= count(&cost, "rescale"));
            prop_assert_eq!(cost.terms().iter().filter(|t| t.always).count(), 11);
        }
    }

    #[test]
    fn factors_in_log_space_stay_within_their_term() {
        // α = ε = 0 and a reading far from every recorded value: factors in log space
        let params = Params {
            alpha: 0.0,
            obs_epsilon: 0.0,
            ..Params::default()
        };
        let mut model = Model::new(
            vec![
                Channel::sensor("a", 0.0, 1.0, 0.005),
                Channel::motor("v", -1.0, 1.0),
            ],
            params,
        )
        .unwrap();
        for len in [30, 50] {
            let sensors = (0..len).map(|t| vec![0.4 + 0.005 * t as f64]).collect();
            model
                .add_demo(Demonstration::new(sensors, vec![vec![0.0]; len]))
                .unwrap();
        }
        let (got, cost) = counted(&model, &[0.0]);
        assert!(got[Work::LogSpace as usize] > 0, "factors in log space");
        assert!(got[Work::LogSpace as usize] <= count(&cost, "log space"));
    }

    #[test]
    fn the_error_names_the_cap_the_shape_and_the_terms() {
        let mut model = model(&[200; 4], &[1.0; 30], 2, Params::default(), 1);
        let cost = model.step_cost().unwrap();
        model.set_limits(crate::Limits {
            max_step_work: cost.work() - 1,
            ..crate::Limits::default()
        });
        let error = model.replay().unwrap_err();
        let text = error.message();
        for part in [
            format!("max_step_work = {}", cost.work() - 1),
            format!("does {} ns of work", cost.work()),
            "4 demonstrations, 800 samples, 30 sensors, 2 motors, oversampling 3".into(),
            "erf 24000 × 4 ns".into(),
            "fallback".into(),
        ] {
            assert!(text.contains(&part), "no '{part}' in: {text}");
        }
        model.set_limits(crate::Limits {
            max_step_work: cost.work(),
            ..crate::Limits::default()
        });
        assert!(model.replay().is_ok());
    }
}

#[cfg(test)]
mod defaults {
    use crate::{Channel, Demonstration, Limits, Model, Params};

    /// The work of a step of `demos` demonstrations of `samples` samples with `sensors`
    /// sensors and two motors at the default parameters, from ten of them: every term
    /// but the step's own grows with the demonstrations.
    fn work_of(demos: u64, samples: usize, sensors: usize) -> (u64, f64) {
        let mut channels: Vec<Channel> = (0..sensors)
            .map(|k| Channel::sensor(&format!("s{k}"), -1.0, 1.0, 0.1))
            .collect();
        channels.push(Channel::motor("left", -1.0, 1.0));
        channels.push(Channel::motor("right", -1.0, 1.0));
        let mut model = Model::new(channels, Params::default()).unwrap();
        for d in 0..10 {
            let row = |t: usize| -> Vec<f64> {
                (0..sensors)
                    .map(|k| ((t * (k + 1) + d) as f64 * 0.01).sin())
                    .collect()
            };
            let sensors = (0..samples).map(row).collect();
            let motors = (0..samples)
                .map(|t| vec![0.0, (t as f64 * 0.01).cos()])
                .collect();
            model.add_demo(Demonstration::new(sensors, motors)).unwrap();
        }
        let cost = model.step_cost().unwrap();
        let step = cost.term("step").unwrap().work();
        let scale = demos as f64 / 10.0;
        let work = (cost.work() as f64 - step) * scale + step;
        let estimate = (cost.estimate() - step * 1e-9) * scale + step * 1e-9;
        (work as u64, estimate)
    }

    #[test]
    fn the_default_cap_holds_ten_thousand_demonstrations_of_a_thousand_samples_and_eight_sensors() {
        let cap = Limits::default().max_step_work;
        let (work, estimate) = work_of(10_000, 1_000, 8);
        assert!(work <= cap, "10,000×1,000×8: {work} ns of work, cap {cap}");
        assert!(
            work as f64 > 0.5 * cap as f64,
            "a cap far above the set: {work}"
        );
        assert!((0.3..1.0).contains(&estimate), "estimate {estimate} s");
        // The shape the old cap (cells × W) passed as 1.1 ms and that took 66–70 ms a
        // step: its estimate is that time now.
        let (_, estimate) = work_of(200, 50, 1022);
        assert!(
            (0.04..0.12).contains(&estimate),
            "200×50×1022: {estimate} s"
        );
        // At the corner of the default caps: 100,000 demonstrations of 2 samples with
        // 1,022 sensors (the old cap's 4.8 × 10^6 cell updates) is refused.
        let (work, _) = work_of(100_000, 2, 1022);
        assert!(work > cap, "100,000×2×1022: {work} ns");
        // twice the sensors, or three times the demonstrations: refused
        for (demos, sensors) in [(10_000, 16), (30_000, 8)] {
            let (work, estimate) = work_of(demos, 1_000, sensors);
            assert!(work > cap, "{demos}×1,000×{sensors}: {work} ns");
            assert!(estimate > 1.0, "{demos}×1,000×{sensors}: {estimate} s");
        }
    }
}
