//! Memory of the poster over a set of trials (paper §4.5): outcome counts for
//! each way the memory went ([`Memory`], followed during each replay).

use crate::run::poster::{applies, Memory};
use crate::run::trial::Trial;
use crate::tasks::{Outcome, Task};
use serde::Serialize;
use std::collections::BTreeMap;

/// Outcome counts for each way the memory went, over a set of trials.
#[derive(Clone, Debug, Serialize)]
pub struct MemoryTable {
    #[serde(skip)]
    task: Task,
    /// memory → outcome → count (every class and outcome present, zeros included).
    #[serde(flatten)]
    counts: BTreeMap<Memory, BTreeMap<&'static str, usize>>,
}

impl MemoryTable {
    /// `None` unless every trial followed the memory of its poster.
    pub fn of(task: Task, trials: &[Trial]) -> Option<MemoryTable> {
        if trials.is_empty() || !applies(task) {
            return None;
        }
        let zeros: BTreeMap<&'static str, usize> =
            task.outcomes().iter().map(|o| (o.name(), 0)).collect();
        let mut counts: BTreeMap<Memory, _> =
            Memory::ALL.iter().map(|m| (*m, zeros.clone())).collect();
        for t in trials {
            *counts.get_mut(&t.memory?)?.get_mut(t.outcome.name())? += 1;
        }
        Some(MemoryTable { task, counts })
    }

    pub fn count(&self, memory: Memory, outcome: Outcome) -> usize {
        self.counts[&memory][outcome.name()]
    }

    /// A plain-text table: one line per way the memory went, one column per outcome.
    pub fn table(&self) -> String {
        let outcomes = self.task.outcomes();
        let mut s = format!("{:<20}", "memory of the poster");
        for o in outcomes {
            s += &format!("{:>12}", o.name());
        }
        s += &format!("{:>8}\n", "all");
        for (m, row) in &self.counts {
            s += &format!("  {:<18}", m.name());
            for o in outcomes {
                s += &format!("{:>12}", row[o.name()]);
            }
            s += &format!("{:>8}\n", row.values().sum::<usize>());
        }
        s
    }
}
