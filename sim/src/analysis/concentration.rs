//! Effective demonstrations: how concentrated the posterior over the
//! demonstrations is where the robot passes the memory's checkpoints.

use crate::run::poster::applies;
use crate::run::trial::Trial;
use crate::tasks::Task;
use crate::world::{AREA_EAST, AREA_WEST, BRANCH_X};
use serde::Serialize;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Pose;
    use crate::tasks::Outcome;

    fn east(xs: &[f64]) -> Vec<Pose> {
        xs.iter().map(|&x| Pose::new(x, 0.0, 0.0)).collect()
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
}
