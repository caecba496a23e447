//! Outcome counts and rates of a set of trials.

use crate::tasks::{Outcome, Task};
use serde::Serialize;
use std::collections::BTreeMap;

/// Outcome counts of a set of trials.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub task: Task,
    pub trials: usize,
    /// Fraction of trials per outcome class of the task.
    pub outcomes: BTreeMap<&'static str, f64>,
    pub counts: BTreeMap<&'static str, usize>,
}

impl Summary {
    pub fn new(task: Task, outcomes: impl IntoIterator<Item = Outcome>) -> Self {
        let mut counts: BTreeMap<&'static str, usize> =
            task.outcomes().iter().map(|o| (o.name(), 0)).collect();
        let mut trials = 0;
        for o in outcomes {
            *counts.entry(o.name()).or_default() += 1;
            trials += 1;
        }
        let outcomes = counts
            .iter()
            .map(|(k, &c)| (*k, c as f64 / trials.max(1) as f64))
            .collect();
        Summary {
            task,
            trials,
            outcomes,
            counts,
        }
    }

    pub fn rate(&self, outcome: Outcome) -> f64 {
        self.outcomes.get(outcome.name()).copied().unwrap_or(0.0)
    }

    /// A plain-text table, one line per outcome class.
    pub fn table(&self) -> String {
        let mut s = format!(
            "{:<14}{:>8}{:>9}\n",
            format!("{}", self.task),
            "count",
            "rate"
        );
        for o in self.task.outcomes() {
            let c = self.counts.get(o.name()).copied().unwrap_or(0);
            s += &format!(
                "  {:<12}{:>8}{:>8.1}%\n",
                o.name(),
                c,
                100.0 * self.rate(*o)
            );
        }
        s += &format!("  {:<12}{:>8}\n", "trials", self.trials);
        s
    }
}
