//! Collisions by place: where the trials first touched a wall, and how the
//! runs that touched one ended otherwise.

use crate::run::trial::Trial;
use crate::tasks::{self, Outcome, Task};
use crate::world::{Maze, Place};

/// Where the trials' first contacts with a wall happened, in the order of
/// [`Place::ALL`] (trials without contact are not counted).
pub fn first_contacts(trials: &[Trial]) -> Vec<(Place, usize)> {
    Place::ALL
        .iter()
        .map(|&place| {
            let n = trials
                .iter()
                .filter_map(|t| t.episode.first_contact)
                .filter(|p| Place::of(p.position) == place)
                .count();
            (place, n)
        })
        .collect()
}

/// How the runs that touched a wall ended apart from the contact: the outcome
/// each would have been given had the contact not counted, over the task's
/// outcomes other than collision (zeros included). A brush after which a replay
/// still reaches its goal shows up here as a success.
pub fn collision_ends(task: Task, trials: &[Trial]) -> Vec<(Outcome, usize)> {
    let mut counts: Vec<(Outcome, usize)> = task
        .outcomes()
        .iter()
        .filter(|o| **o != Outcome::Collision)
        .map(|o| (*o, 0))
        .collect();
    for t in trials.iter().filter(|t| t.episode.collided) {
        let mut untouched = t.episode.clone();
        untouched.collided = false;
        let outcome = tasks::classify(&t.setup, &Maze::new(t.setup.config), &untouched);
        if let Some(c) = counts.iter_mut().find(|(o, _)| *o == outcome) {
            c.1 += 1;
        }
    }
    counts
}

/// One line: how the runs that touched a wall ended otherwise.
pub fn collision_ends_line(task: Task, trials: &[Trial]) -> String {
    let ends = collision_ends(task, trials);
    let (total, list) = list_counts(ends.iter().map(|(o, n)| (o.name(), *n)));
    format!("runs that touched a wall ({total}), by how they ended otherwise: {list}\n")
}

/// One line: where the first contacts happened.
pub fn first_contacts_line(trials: &[Trial]) -> String {
    let contacts = first_contacts(trials);
    let (total, list) = list_counts(contacts.iter().map(|(p, n)| (p.name(), *n)));
    format!("first contact with a wall ({total} runs): {list}\n")
}

/// The sum of named counts, and the counts as "name n, name n, …".
fn list_counts<'a>(counts: impl Iterator<Item = (&'a str, usize)>) -> (usize, String) {
    let (mut total, mut parts) = (0, vec![]);
    for (name, n) in counts {
        total += n;
        parts.push(format!("{name} {n}"));
    }
    (total, parts.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::test_trial::trial;
    use crate::robot::Pose;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn a_brush_on_the_way_to_the_right_room_ends_as_a_success() {
        // green poster: the green room is the target
        let ended_at = |x: f64, y: f64, collided: bool| {
            let mut t = trial(60.0, 0.0, Outcome::Collision);
            t.episode.trace.push(Pose::new(x, y, FRAC_PI_2));
            t.episode.collided = collided;
            t
        };
        let trials = [
            ended_at(113.0, 30.0, true),  // in the green room
            ended_at(133.0, 0.0, true),   // in the red room
            ended_at(100.0, 0.0, true),   // in the corridor
            ended_at(113.0, 30.0, false), // no contact: not counted
        ];
        let ends = collision_ends(Task::GoToRoom, &trials);
        assert_eq!(
            ends,
            [
                (Outcome::Success, 1),
                (Outcome::WrongRoom, 1),
                (Outcome::Stopped, 1)
            ]
        );
        assert_eq!(
            collision_ends_line(Task::GoToRoom, &trials),
            "runs that touched a wall (3), by how they ended otherwise: success 1, wrong_room 1, stopped 1\n"
        );
    }
}
