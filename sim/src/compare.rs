//! The comparison with Gaussian processes of the paper's §5: btr and the DGP,
//! RaGP and RpGP controllers of `btr-baselines`, trained on the same
//! demonstrations and run on the same test setups with the same trial seeds,
//! so that trial k starts from the same placement for every controller.

use crate::analysis::summary::{StoredSummary, Summary};
use crate::plots::{self, OutcomePanel};
use crate::run::record::Recording;
use crate::run::trial::Trial;
use crate::run::{model, parallel, record, replay};
use crate::tasks::{self, Outcome, Setup, Task, COMPLEX_STARTS, LOOK_START_X};
use anyhow::{anyhow, bail, Context, Result};
use btr_baselines::{Controller, Dgp, FitOptions, Ragp, Rpgp};
use indicatif::{ProgressBar, ProgressFinish, ProgressStyle};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The protocols of §5.2, one per panel of Figs. 14–17.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Protocol {
    /// Fig. 14 left: look task, trained and tested from the middle start.
    #[serde(rename = "look")]
    Look,
    /// Fig. 14 right: look task, trained from three starts, tested over a wider interval.
    #[serde(rename = "look-3")]
    Look3,
    /// Fig. 15.
    #[serde(rename = "dead-end")]
    DeadEnd,
    /// Fig. 16.
    #[serde(rename = "go-to-room")]
    GoToRoom,
    /// Fig. 17.
    #[serde(rename = "complex")]
    Complex,
}

/// Demonstrations per starting position in the look protocols (§5.2.1: 40 and 3 × 40).
pub const LOOK_DEMOS_PER_START: usize = 40;

/// Test start offsets of the three-start look protocol (cm from the middle start):
/// 5 to 19 cm from the dead end, 1 cm wider on each side than the training
/// starts (6, 12, 18 cm), as far as the dead end allows.
pub fn look3_test_offsets() -> Vec<f64> {
    (-7..=7).map(|k| k as f64).collect()
}

/// The controllers compared, in table order.
pub const CONTROLLERS: [&str; 4] = ["BTR", "DGP", "RaGP", "RpGP"];

impl Protocol {
    pub const ALL: [Protocol; 5] = [
        Protocol::Look,
        Protocol::Look3,
        Protocol::DeadEnd,
        Protocol::GoToRoom,
        Protocol::Complex,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Protocol::Look => "look",
            Protocol::Look3 => "look-3",
            Protocol::DeadEnd => "dead-end",
            Protocol::GoToRoom => "go-to-room",
            Protocol::Complex => "complex",
        }
    }

    /// The task whose outcome classes the trials end in.
    pub fn task(self) -> Task {
        match self {
            Protocol::Look | Protocol::Look3 => Task::Look,
            Protocol::DeadEnd => Task::DeadEnd,
            Protocol::GoToRoom => Task::GoToRoom,
            Protocol::Complex => Task::Complex,
        }
    }

    /// The paper's figure and its panel.
    pub fn figure(self) -> &'static str {
        match self {
            Protocol::Look => "Fig. 14 left",
            Protocol::Look3 => "Fig. 14 right",
            Protocol::DeadEnd => "Fig. 15",
            Protocol::GoToRoom => "Fig. 16",
            Protocol::Complex => "Fig. 17",
        }
    }

    /// The paper's number of trials for this protocol.
    pub fn paper_trials(self) -> usize {
        match self {
            Protocol::Look | Protocol::GoToRoom => 800,
            Protocol::Look3 | Protocol::Complex => 13_600,
            Protocol::DeadEnd => 16_000,
        }
    }

    /// One entry per demonstration to record. The look protocols record 40
    /// runs per start (three starts: those of the complex task); the others
    /// use the training sets of §4.
    pub fn training_setups(self) -> Vec<Setup> {
        match self {
            Protocol::Look => vec![Setup::look(0.0); LOOK_DEMOS_PER_START],
            Protocol::Look3 => COMPLEX_STARTS
                .iter()
                .flat_map(|&x| vec![Setup::look(x - LOOK_START_X); LOOK_DEMOS_PER_START])
                .collect(),
            _ => tasks::training_setups(self.task()),
        }
    }

    /// The test conditions, cycled through by successive trials.
    pub fn test_conditions(self) -> Vec<Setup> {
        match self {
            Protocol::Look3 => look3_test_offsets().into_iter().map(Setup::look).collect(),
            _ => tasks::test_conditions(self.task()),
        }
    }

    /// `trials` test setups, cycling through the test conditions.
    pub fn test_setups(self, trials: usize) -> Vec<Setup> {
        let conditions = self.test_conditions();
        (0..trials)
            .map(|k| conditions[k % conditions.len()])
            .collect()
    }
}

impl fmt::Display for Protocol {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Outcome counts of one test condition.
#[derive(Clone, Debug, Serialize)]
pub struct ConditionCounts {
    pub condition: String,
    pub counts: BTreeMap<&'static str, usize>,
}

/// What one controller did over the trials of a protocol.
#[derive(Clone, Debug, Serialize)]
pub struct ControllerResult {
    #[serde(flatten)]
    pub summary: Summary,
    /// Periods a run may last: 2 × the longest demonstration for btr (which
    /// ends runs itself), 1.1 × for the Gaussian processes (§5.2.2).
    pub time_limit: usize,
    /// Counts per test condition, in the order of the protocol's conditions.
    pub by_condition: Vec<ConditionCounts>,
}

impl ControllerResult {
    fn new(task: Task, time_limit: usize, trials: &[Trial]) -> Self {
        let mut by_condition: Vec<ConditionCounts> = vec![];
        for t in trials {
            let label = t.setup.label();
            if !by_condition.iter().any(|c| c.condition == label) {
                let outcomes = trials
                    .iter()
                    .filter(|x| x.setup.label() == label)
                    .map(|x| x.outcome);
                let counts = Summary::new(task, outcomes).counts;
                by_condition.push(ConditionCounts {
                    condition: label,
                    counts,
                });
            }
        }
        ControllerResult {
            summary: Summary::new(task, trials.iter().map(|t| t.outcome)),
            time_limit,
            by_condition,
        }
    }
}

/// The result of one protocol for all controllers.
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    #[serde(rename = "task")]
    pub protocol: Protocol,
    pub trials: usize,
    pub seed: u64,
    pub record_seed: u64,
    pub demos: usize,
    /// The Gaussian processes' caps and optimiser budget.
    pub gp_fit: GpFit,
    /// Keyed by controller name: BTR, DGP, RaGP, RpGP.
    pub controllers: BTreeMap<&'static str, ControllerResult>,
}

/// Most trials drawn per traces picture (the first ones of the run).
pub const TRACES_SHOWN: usize = 100;

/// The parts of the Gaussian processes' `FitOptions` a run reports.
#[derive(Clone, Debug, Serialize)]
pub struct GpFit {
    pub max_points: usize,
    pub max_fit_points: usize,
    pub restarts: usize,
    pub max_iters: u64,
}

impl From<&FitOptions> for GpFit {
    fn from(f: &FitOptions) -> Self {
        GpFit {
            max_points: f.max_points,
            max_fit_points: f.max_fit_points,
            restarts: f.restarts,
            max_iters: f.max_iters,
        }
    }
}

/// Sizes and seeds of a comparison run.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    pub trials: usize,
    /// Evaluation seed; also seeds the Gaussian processes' fits.
    pub seed: u64,
    pub record_seed: u64,
    /// Keep this many of the protocol's demonstrations, evenly across its conditions.
    pub demos: Option<usize>,
    /// Progress bars and training status on stderr (when it is a terminal).
    pub progress: bool,
    /// Draw each controller's traces to `DIR/traces-PROTOCOL-CONTROLLER.png`.
    pub traces: Option<PathBuf>,
    /// How the Gaussian processes are fitted; the seed is replaced by `seed`.
    pub fit: FitOptions,
}

impl RunOptions {
    /// Summarises one controller's trials, drawing their traces if asked to.
    fn result(
        &self,
        protocol: Protocol,
        name: &str,
        time_limit: usize,
        trials: &[Trial],
    ) -> Result<ControllerResult> {
        if let Some(dir) = &self.traces {
            let shown = &trials[..trials.len().min(TRACES_SHOWN)];
            let path = dir.join(format!("traces-{protocol}-{name}.png"));
            let title = format!(
                "{name} on {protocol}: the first {} of {} trials",
                shown.len(),
                trials.len()
            );
            plots::traces(&path, protocol.task(), shown, &title)?;
        }
        Ok(ControllerResult::new(protocol.task(), time_limit, trials))
    }
}

fn spinner(message: String, show: bool) -> ProgressBar {
    if !show || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new_spinner().with_finish(ProgressFinish::AndClear);
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg} {elapsed}").expect("valid template"),
    );
    bar.set_message(message);
    bar.enable_steady_tick(Duration::from_millis(200));
    bar
}

/// The three Gaussian-process controllers trained on the same demonstrations.
pub struct Baselines {
    pub dgp: Dgp,
    pub ragp: Ragp,
    pub rpgp: Rpgp,
    /// ⌈1.1 × the longest demonstration⌉ periods.
    pub time_limit: usize,
}

/// Trains DGP, RaGP and RpGP (in parallel) on `recordings` with `options`.
pub fn train_baselines(recordings: &[Recording], options: &FitOptions) -> Result<Baselines> {
    let demos: Vec<_> = recordings.iter().map(Recording::gp_demonstration).collect();
    let (dgp, (ragp, rpgp)) = rayon::join(
        || Dgp::train(&demos, options),
        || {
            rayon::join(
                || Ragp::train(&demos, options),
                || Rpgp::train(&demos, options),
            )
        },
    );
    Ok(Baselines {
        dgp: dgp.context("training DGP")?,
        ragp: ragp.context("training RaGP")?,
        rpgp: rpgp.context("training RpGP")?,
        time_limit: btr_baselines::time_limit(&demos),
    })
}

/// Runs a Gaussian-process controller on the setups and summarises its trials.
fn gp_result<C: Controller + Clone + Sync>(
    c: &C,
    limit: usize,
    protocol: Protocol,
    setups: &[Setup],
    o: &RunOptions,
) -> Result<ControllerResult> {
    let label = format!("{protocol}: {}", c.name());
    let trials = parallel::run_controller_trials(
        c,
        limit,
        setups,
        o.seed,
        o.progress.then_some(label.as_str()),
    )?;
    o.result(protocol, c.name(), limit, &trials)
}

/// Records the protocol's demonstrations, builds btr and the three Gaussian
/// processes from them and runs every controller on the same `trials` test setups.
pub fn run(protocol: Protocol, o: &RunOptions) -> Result<Comparison> {
    if o.trials == 0 {
        bail!("the number of trials must be at least 1");
    }
    let recorded = {
        let _status = spinner(format!("{protocol}: recording demonstrations"), o.progress);
        record::record_setups(&protocol.training_setups(), o.record_seed)
    };
    let chosen = match o.demos {
        None => recorded,
        Some(0) => bail!("the number of demonstrations must be at least 1"),
        Some(k) if k > recorded.len() => {
            bail!(
                "{k} demonstrations asked for: the {protocol} protocol records {}",
                recorded.len()
            )
        }
        Some(k) => record::select_even(&recorded, k),
    };
    let setups = protocol.test_setups(o.trials);

    let model = model::build_model(&chosen, &model::paper_params())?;
    let btr = {
        let label = format!("{protocol}: BTR");
        let trials = parallel::run_trials(
            &model,
            &setups,
            o.seed,
            o.progress.then_some(label.as_str()),
        )?;
        o.result(protocol, "BTR", replay::time_limit(&model), &trials)?
    };
    let gps = {
        let _status = spinner(
            format!("{protocol}: fitting DGP, RaGP and RpGP"),
            o.progress,
        );
        train_baselines(
            &chosen,
            &FitOptions {
                seed: o.seed,
                ..o.fit.clone()
            },
        )?
    };
    let limit = gps.time_limit;
    let mut controllers = BTreeMap::new();
    controllers.insert("BTR", btr);
    controllers.insert("DGP", gp_result(&gps.dgp, limit, protocol, &setups, o)?);
    controllers.insert("RaGP", gp_result(&gps.ragp, limit, protocol, &setups, o)?);
    controllers.insert("RpGP", gp_result(&gps.rpgp, limit, protocol, &setups, o)?);
    Ok(Comparison {
        protocol,
        trials: o.trials,
        seed: o.seed,
        record_seed: o.record_seed,
        demos: chosen.len(),
        gp_fit: GpFit::from(&o.fit),
        controllers,
    })
}

impl Comparison {
    /// Outcome rates side by side, one column per controller.
    pub fn table(&self) -> String {
        let mut s = format!(
            "{} ({}): {} trials, {} demonstrations, seed {}, record seed {}\n",
            self.protocol,
            self.protocol.figure(),
            self.trials,
            self.demos,
            self.seed,
            self.record_seed
        );
        s += &format!("  {:<14}", "outcome");
        for name in CONTROLLERS {
            s += &format!("{name:>9}");
        }
        s += "\n";
        for &o in self.protocol.task().outcomes() {
            s += &format!("  {:<14}", o.name());
            for name in CONTROLLERS {
                s += &format!("{:>8.1}%", 100.0 * self.rate(name, o));
            }
            s += "\n";
        }
        s
    }

    /// The fraction of trials of controller `name` ending in `outcome` (0 if unknown).
    pub fn rate(&self, name: &str, outcome: Outcome) -> f64 {
        self.controllers
            .get(name)
            .map_or(0.0, |c| c.summary.rate(outcome))
    }

    /// What the outcome-bar pictures show of this comparison.
    pub fn bars(&self) -> ProtocolBars {
        ProtocolBars {
            protocol: self.protocol,
            trials: self.trials,
            demos: self.demos,
            seed: self.seed,
            record_seed: self.record_seed,
            controllers: CONTROLLERS
                .iter()
                .filter_map(|&n| {
                    self.controllers
                        .get(n)
                        .map(|c| (n.to_string(), c.summary.clone()))
                })
                .collect(),
        }
    }
}

/// One protocol's outcomes per controller, as drawn (from a run, or read back
/// from the JSON lines `compare --json` printed).
pub struct ProtocolBars {
    pub protocol: Protocol,
    pub trials: usize,
    pub demos: usize,
    pub seed: u64,
    pub record_seed: u64,
    /// In table order: BTR, DGP, RaGP, RpGP.
    pub controllers: Vec<(String, Summary)>,
}

impl ProtocolBars {
    fn panel(&self) -> OutcomePanel {
        OutcomePanel {
            title: format!(
                "{} ({}): {} trials, {} demos",
                self.protocol,
                self.protocol.figure(),
                self.trials,
                self.demos
            ),
            x_label: "controller".into(),
            bars: self.controllers.clone(),
            marked: None,
        }
    }
}

/// What the controllers' names stand for, under the comparison's pictures.
pub const CONTROLLER_NOTES: [&str; 4] = [
    "BTR: Bayesian Trajectory Replay (btr, θτ = 0.3, θI = 1e-8, α = 0.01).",
    "DGP: a Gaussian process from the time step to the command (t ↦ u).",
    "RaGP: a Gaussian process from the sensor readings to the command (z ↦ u).",
    "RpGP: one Gaussian process per time step t, from the readings at t to the command at t (z_t ↦ u_t).",
];

/// Stacked outcome bars (Figs. 14–17), one panel per protocol in rows of
/// three, to a PNG or SVG file.
pub fn draw(path: &Path, protocols: &[ProtocolBars]) -> Result<()> {
    let seeds: Vec<String> = {
        let mut s: Vec<String> = protocols.iter().map(|c| c.seed.to_string()).collect();
        s.dedup();
        s
    };
    let title = format!(
        "btr and the Gaussian-process baselines (paper §5), seed {}, record seed {}",
        seeds.join("/"),
        protocols.first().map_or(0, |c| c.record_seed)
    );
    let panels: Vec<OutcomePanel> = protocols.iter().map(ProtocolBars::panel).collect();
    let notes: Vec<String> = CONTROLLER_NOTES.iter().map(|n| n.to_string()).collect();
    plots::outcome_bars(
        path,
        &plots::BarChart {
            title: &title,
            panels: &panels,
            columns: 3,
            notes: &notes,
        },
    )
}

/// A line of `compare --json` as read back: what the pictures need.
#[derive(Deserialize)]
struct StoredComparison {
    task: String,
    trials: usize,
    seed: u64,
    record_seed: u64,
    demos: usize,
    controllers: BTreeMap<String, StoredSummary>,
}

/// Reads the JSON lines `compare --json` printed (one protocol per line).
pub fn read_results(path: &Path) -> Result<Vec<ProtocolBars>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    text.lines()
        .enumerate()
        .filter(|(_, line)| !line.trim().is_empty())
        .map(|(k, line)| {
            let at = || format!("{}, line {}", path.display(), k + 1);
            let c: StoredComparison = serde_json::from_str(line).with_context(at)?;
            let protocol = *Protocol::ALL
                .iter()
                .find(|p| p.name() == c.task)
                .ok_or_else(|| anyhow!("{}: unknown protocol '{}'", at(), c.task))?;
            let controllers = CONTROLLERS
                .iter()
                .filter_map(|&n| c.controllers.get(n).map(|s| (n, s)))
                .map(|(n, s)| Ok((n.to_string(), s.summary().with_context(at)?)))
                .collect::<Result<Vec<_>>>()?;
            Ok(ProtocolBars {
                protocol,
                trials: c.trials,
                demos: c.demos,
                seed: c.seed,
                record_seed: c.record_seed,
                controllers,
            })
        })
        .collect()
}
