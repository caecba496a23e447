//! Outcome counts and rates of a set of trials.

use crate::tasks::{Outcome, Task};
use anyhow::{anyhow, bail, Result};
use serde::{Deserialize, Serialize};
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
        for o in outcomes {
            *counts.entry(o.name()).or_default() += 1;
        }
        Summary::of_counts(task, counts)
    }

    /// The rates of `counts`, which hold every outcome class of the task.
    fn of_counts(task: Task, counts: BTreeMap<&'static str, usize>) -> Self {
        let trials = counts.values().sum::<usize>();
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

    /// The summary of `counts` (outcome name → trials) of the task named `task`,
    /// as a summary's JSON gives them; an unknown name is an error naming it.
    pub fn from_counts(task: &str, counts: &BTreeMap<String, usize>) -> Result<Self> {
        let task = *Task::ALL
            .iter()
            .find(|t| t.name() == task)
            .ok_or_else(|| anyhow!("unknown task '{task}'"))?;
        let mut all: BTreeMap<&'static str, usize> =
            task.outcomes().iter().map(|o| (o.name(), 0)).collect();
        for (name, &count) in counts {
            let outcome = task
                .outcomes()
                .iter()
                .find(|o| o.name() == name)
                .ok_or_else(|| anyhow!("'{name}' is not an outcome of the {task} task"))?;
            all.insert(outcome.name(), count);
        }
        if all
            .values()
            .try_fold(0usize, |a, &c| a.checked_add(c))
            .is_none()
        {
            bail!("the counts add up to more than {}", usize::MAX);
        }
        Ok(Summary::of_counts(task, all))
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

/// A summary as its JSON gives it back: the task and the counts (the rates
/// follow from them); other fields are ignored.
#[derive(Clone, Debug, Deserialize)]
pub struct StoredSummary {
    pub task: String,
    pub counts: BTreeMap<String, usize>,
}

impl StoredSummary {
    pub fn summary(&self) -> Result<Summary> {
        Summary::from_counts(&self.task, &self.counts)
    }
}
