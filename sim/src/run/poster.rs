//! Memory of the poster (paper §4.5): how much of the posterior sits on the
//! demonstrations that went to the trial's target room, and where a replay
//! that forgot the poster's colour lost it.
//!
//! The library is a Bayesian filter over (demonstration, time); the colour seen
//! at the poster is remembered only as "the demonstrations that saw this colour
//! keep their mass". Following that mass along a replay tells apart a replay
//! that misread the poster from one that forgot it in the corridor or at the
//! junction, and from one that remembered but still failed.
//!
//! This module follows that mass during one replay; the tables over many
//! trials are in `analysis/memory.rs`.

use crate::robot::Pose;
use crate::tasks::Task;
use crate::world::{Colour, AREA_EAST, BRANCH_X};
use btr::Model;
use serde::Serialize;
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
    fn groups_come_from_the_names_or_not_at_all() {
        let params = crate::run::model::paper_params();
        let recordings =
            crate::run::record::select_even(&crate::run::record::record(Task::GoToRoom, 1), 8);
        let model = crate::run::model::build_model(&recordings, &params).unwrap();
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

        let mut unnamed = btr::Model::new(crate::run::model::channels(), params).unwrap();
        unnamed
            .add_demo(recordings[0].demonstration("a run"))
            .unwrap();
        assert!(PosterGroups::of(&unnamed).is_none());
    }
}
