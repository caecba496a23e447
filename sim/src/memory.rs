//! Memory of the poster (paper §4.5): how much of the posterior sits on the
//! demonstrations that went to the trial's target room, and where a replay
//! that forgot the poster's colour lost it.
//!
//! The library is a Bayesian filter over (demonstration, time); the colour seen
//! at the poster is remembered only as "the demonstrations that saw this colour
//! keep their mass". Following that mass along a replay tells apart a replay
//! that misread the poster from one that forgot it in the corridor or at the
//! junction, and from one that remembered but still failed.

use crate::eval::Trial;
use crate::robot::Pose;
use crate::tasks::{Outcome, Task};
use crate::world::{Colour, AREA_EAST, AREA_WEST, BRANCH_X};
use btr::Model;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt;

/// Which demonstrations went to the room of each poster colour, read from the
/// demonstrations' names ("… red poster on green"), as this simulator names
/// them. `None` when a name does not say (e.g. a demo set from elsewhere).
#[derive(Clone, Debug)]
pub struct PosterGroups {
    poster: Vec<Colour>,
}

impl PosterGroups {
    pub fn of(model: &Model) -> Option<PosterGroups> {
        let poster = (0..model.demo_count())
            .map(|i| {
                let name = model.demonstration(i)?.name?;
                [Colour::Red, Colour::Green]
                    .into_iter()
                    .find(|c| name.contains(&format!("{c} poster")))
            })
            .collect::<Option<Vec<_>>>()?;
        Some(PosterGroups { poster })
    }

    /// Σ p(I = i) over the demonstrations whose poster was `target`.
    pub fn mass_on(&self, target: Colour, trajectory_probabilities: &[f64]) -> f64 {
        self.poster
            .iter()
            .zip(trajectory_probabilities)
            .filter(|(c, _)| **c == target)
            .map(|(_, p)| p)
            .sum()
    }
}

/// Where a replay's mass on the target room's demonstrations first fell below
/// one half, by the robot's position at three checkpoints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Memory {
    /// Still at least one half when the run ended.
    Held,
    /// Already below one half when the robot left the wider area: the poster
    /// was misread or forgotten during the look and the turn after it.
    LostAtLook,
    /// Lost in the right corridor, before the branch to the green room.
    LostInCorridor,
    /// Lost at the junction or in a room.
    LostAtJunction,
}

impl Memory {
    pub const ALL: [Memory; 4] = [
        Memory::Held,
        Memory::LostAtLook,
        Memory::LostInCorridor,
        Memory::LostAtJunction,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Memory::Held => "held",
            Memory::LostAtLook => "lost_at_look",
            Memory::LostInCorridor => "lost_in_corridor",
            Memory::LostAtJunction => "lost_at_junction",
        }
    }

    /// Classifies one replay from its trace (pose at each reading, then the
    /// final pose) and the target mass after each reading. A checkpoint the
    /// robot never reached takes the last value.
    pub fn classify(trace: &[Pose], target_mass: &[f64]) -> Option<Memory> {
        let last = *target_mass.last()?;
        let at = |x: f64| {
            trace
                .iter()
                .zip(target_mass)
                .find(|(p, _)| p.position.x > x)
                .map_or(last, |(_, m)| *m)
        };
        Some(if at(AREA_EAST) < 0.5 {
            Memory::LostAtLook
        } else if at(BRANCH_X.0) < 0.5 {
            Memory::LostInCorridor
        } else if last < 0.5 {
            Memory::LostAtJunction
        } else {
            Memory::Held
        })
    }
}

impl fmt::Display for Memory {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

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

/// Where the posterior stands at the memory's checkpoints: the mean effective
/// number of demonstrations (1/Σ p(I = i)², see [`Trial::effective_demos`]) over
/// the trials that reached each checkpoint, and how many did.
#[derive(Clone, Debug, Serialize)]
pub struct Concentration {
    /// On leaving the left corridor (none in go-to-room, which starts past it).
    pub leaving_left_corridor: Checkpoint,
    pub leaving_wider_area: Checkpoint,
    pub at_branch: Checkpoint,
}

#[derive(Clone, Copy, Debug, Serialize)]
pub struct Checkpoint {
    pub trials: usize,
    /// `None` when no trial reached the checkpoint.
    pub mean_effective_demos: Option<f64>,
}

impl Concentration {
    pub fn of(task: Task, trials: &[Trial]) -> Option<Concentration> {
        if !applies(task) || trials.iter().any(|t| t.effective_demos.is_empty()) {
            return None;
        }
        let at = |x: f64| {
            // the first reading past x, for the trials that got there from before it
            let values: Vec<f64> = trials
                .iter()
                .filter(|t| t.episode.trace.first().is_some_and(|p| p.position.x <= x))
                .filter_map(|t| {
                    t.episode
                        .trace
                        .iter()
                        .zip(&t.effective_demos)
                        .find(|(p, _)| p.position.x > x)
                        .map(|(_, n)| *n)
                })
                .collect();
            Checkpoint {
                trials: values.len(),
                mean_effective_demos: (!values.is_empty())
                    .then(|| values.iter().sum::<f64>() / values.len() as f64),
            }
        };
        Some(Concentration {
            leaving_left_corridor: at(AREA_WEST),
            leaving_wider_area: at(AREA_EAST),
            at_branch: at(BRANCH_X.0),
        })
    }

    /// One line for the eval table.
    pub fn line(&self) -> String {
        let show = |c: &Checkpoint| match c.mean_effective_demos {
            Some(n) => format!("{n:.2} ({} runs)", c.trials),
            None => "-".to_string(),
        };
        format!(
            "effective number of demonstrations (1/Σp²): leaving the left corridor {}, leaving the wider area {}, at the branch {}\n",
            show(&self.leaving_left_corridor),
            show(&self.leaving_wider_area),
            show(&self.at_branch)
        )
    }
}

/// Whether `task` has a poster to remember.
pub fn applies(task: Task) -> bool {
    matches!(task, Task::GoToRoom | Task::Complex)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn east(xs: &[f64]) -> Vec<Pose> {
        xs.iter().map(|&x| Pose::new(x, 0.0, 0.0)).collect()
    }

    #[test]
    fn the_checkpoints_follow_the_robot() {
        let trace = east(&[60.0, 85.0, 100.0, 110.0, 130.0, 135.0]);
        let classify = |m: &[f64]| Memory::classify(&trace, m).unwrap();
        assert_eq!(classify(&[1.0, 1.0, 1.0, 1.0, 0.9]), Memory::Held);
        assert_eq!(classify(&[1.0, 0.2, 0.9, 0.9, 0.9]), Memory::LostAtLook);
        assert_eq!(classify(&[1.0, 0.9, 0.1, 0.2, 0.9]), Memory::LostInCorridor);
        assert_eq!(classify(&[1.0, 0.9, 0.9, 0.9, 0.3]), Memory::LostAtJunction);
        // never left the wider area: the last value decides, at the look
        let stuck = east(&[60.0, 61.0, 62.0]);
        assert_eq!(
            Memory::classify(&stuck, &[0.9, 0.4]),
            Some(Memory::LostAtLook)
        );
        assert_eq!(Memory::classify(&stuck, &[]), None);
    }

    #[test]
    fn concentration_is_read_where_the_robot_passes_each_checkpoint() {
        let trial = |xs: &[f64], n: &[f64]| Trial {
            setup: crate::tasks::Setup::complex(12.0, crate::world::PosterConfig::FIG2),
            episode: crate::episode::Episode {
                trace: east(xs),
                ..Default::default()
            },
            outcome: Outcome::Success,
            target_mass: vec![],
            memory: None,
            effective_demos: n.to_vec(),
        };
        let trials = [
            trial(&[30.0, 45.0, 85.0, 110.0, 120.0], &[10.0, 4.0, 2.0, 1.0]),
            // stopped in the wider area: counted only at the first checkpoint
            trial(&[30.0, 50.0, 60.0], &[8.0, 2.0]),
        ];
        let c = Concentration::of(Task::Complex, &trials).unwrap();
        assert_eq!(c.leaving_left_corridor.trials, 2);
        assert_eq!(c.leaving_left_corridor.mean_effective_demos, Some(3.0));
        assert_eq!(c.leaving_wider_area.trials, 1);
        assert_eq!(c.leaving_wider_area.mean_effective_demos, Some(2.0));
        assert_eq!(c.at_branch.mean_effective_demos, Some(1.0));
        // a start past a checkpoint does not count there
        let later = [trial(&[60.0, 85.0, 110.0], &[5.0, 3.0, 1.0])];
        let c = Concentration::of(Task::GoToRoom, &later).unwrap();
        assert_eq!(c.leaving_left_corridor.trials, 0);
        assert!(c.line().contains("leaving the left corridor -"));
        assert!(Concentration::of(Task::Look, &later).is_none());
    }

    #[test]
    fn groups_come_from_the_names_or_not_at_all() {
        let params = crate::eval::paper_params();
        let recordings = crate::eval::select_even(&crate::eval::record(Task::GoToRoom, 1), 8);
        let model = crate::eval::build_model(&recordings, &params).unwrap();
        let groups = PosterGroups::of(&model).expect("the simulator names every demonstration");
        let p = vec![1.0 / 8.0; 8];
        let red = groups.mass_on(Colour::Red, &p);
        let green = groups.mass_on(Colour::Green, &p);
        assert!((red + green - 1.0).abs() < 1e-12);
        let reds = recordings
            .iter()
            .filter(|r| r.setup.target_room() == Colour::Red)
            .count();
        assert!((red - reds as f64 / 8.0).abs() < 1e-12);

        let mut unnamed = btr::Model::new(crate::eval::channels(), params).unwrap();
        unnamed
            .add_demo(recordings[0].demonstration("a run"))
            .unwrap();
        assert!(PosterGroups::of(&unnamed).is_none());
    }
}
