//! The four tasks of the paper's §4: their training and test protocols, the
//! scripts the teleoperators follow, and how a run's outcome is classified.

use crate::demonstrators::{Manoeuvre, Person};
use crate::episode::Episode;
use crate::robot::{wrap_angle, Pose, RADIUS};
use crate::sensors::camera_view;
use crate::world::{
    Colour, Maze, PosterConfig, Vec2, WallKind, BRANCH_X, DEAD_END_X, GREEN_ROOM, LOOK_ZONE,
    POSTER_X, RED_ROOM,
};
use clap::ValueEnum;
use rand::Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI};
use std::fmt;

/// The tasks of §4.2–§4.5.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Task {
    /// Time-driven (§4.3): leave the left corridor, turn left to look at the poster.
    Look,
    /// Sensor-driven (§4.4): drive to 1.5 cm from the dead-end wall without touching the sides.
    DeadEnd,
    /// Memory-driven (§4.5): from facing the poster, go to the room of its colour.
    GoToRoom,
    /// All three (§4.2): from the left corridor, look at the poster, then go to its room.
    Complex,
}

impl Task {
    pub const ALL: [Task; 4] = [Task::Look, Task::DeadEnd, Task::GoToRoom, Task::Complex];

    pub fn name(self) -> &'static str {
        match self {
            Task::Look => "look",
            Task::DeadEnd => "dead-end",
            Task::GoToRoom => "go-to-room",
            Task::Complex => "complex",
        }
    }

    /// Number of training demonstrations the paper records for this task.
    pub fn paper_demo_count(self) -> usize {
        match self {
            Task::Look => 10,
            Task::DeadEnd => 140,
            Task::GoToRoom | Task::Complex => 120,
        }
    }

    /// What the robot must do, and what counts as success (as `classify` decides), in words.
    pub fn rule(self) -> (&'static str, String) {
        match self {
            Task::Look => (
                "drive out of the corridor, turn left to the poster and look at it",
                "the final pose in the grey zone, the camera on the poster".into(),
            ),
            Task::DeadEnd => (
                "drive to the dead end and stop before it",
                format!("the body ends {DEAD_END_TARGET} ± {DEAD_END_TOLERANCE} cm from the wall"),
            ),
            Task::GoToRoom => (
                "from facing the poster, go to the room of its colour",
                "the final pose in that room".into(),
            ),
            Task::Complex => (
                "drive out of the corridor to the poster, look at it, then go to the room of its colour",
                "the final pose in that room".into(),
            ),
        }
    }

    /// The outcomes this task can end with, in table order.
    pub fn outcomes(self) -> &'static [Outcome] {
        match self {
            Task::Look => &[
                Outcome::Success,
                Outcome::Collision,
                Outcome::NotInFront,
                Outcome::NotLooking,
            ],
            Task::DeadEnd => &[Outcome::Success, Outcome::Collision, Outcome::Stopped],
            Task::GoToRoom | Task::Complex => &[
                Outcome::Success,
                Outcome::Collision,
                Outcome::WrongRoom,
                Outcome::Stopped,
            ],
        }
    }
}

impl fmt::Display for Task {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The task was achieved without touching a wall.
    Success,
    /// The body touched a wall at some point.
    Collision,
    /// Ended in the room of the other colour.
    WrongRoom,
    /// Look task: the turn was made outside the zone in front of the poster.
    NotInFront,
    /// Look task: in front of the poster, but the camera is not on it.
    NotLooking,
    /// Ended elsewhere: short of the target, in the corridor, outside any room.
    Stopped,
}

impl Outcome {
    pub const ALL: [Outcome; 6] = [
        Outcome::Success,
        Outcome::Collision,
        Outcome::WrongRoom,
        Outcome::NotInFront,
        Outcome::NotLooking,
        Outcome::Stopped,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Success => "success",
            Outcome::Collision => "collision",
            Outcome::WrongRoom => "wrong_room",
            Outcome::NotInFront => "not_in_front",
            Outcome::NotLooking => "not_looking",
            Outcome::Stopped => "stopped",
        }
    }
}

impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One run's conditions: where the robot is put and how the poster looks.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Setup {
    pub task: Task,
    /// Nominal start pose (before the placement noise).
    pub x: f64,
    pub y: f64,
    pub heading: f64,
    pub config: PosterConfig,
}

/// Nominal start of the look task: 12 cm from the dead end, facing right (the middle start of the complex task).
pub const LOOK_START_X: f64 = 12.0;
/// Starting distances from the dead end in the complex task (cm).
pub const COMPLEX_STARTS: [f64; 3] = [6.0, 12.0, 18.0];
/// Training start gaps of the dead-end task: 14 gaps by steps of 1 cm from 6.3 cm
/// (centre 10 cm from the wall). The paper says "14 distances from 6.3 to
/// 20.3 cm by steps of 1 cm", which is 15 values; we keep its count of 14
/// (140 demonstrations) and its step, so the farthest is 19.3 cm.
pub fn dead_end_training_gaps() -> Vec<f64> {
    (0..14).map(|k| 6.3 + k as f64).collect()
}
/// Test start gaps of the dead-end task: 1 to 20 cm from the wall.
pub fn dead_end_test_gaps() -> Vec<f64> {
    (1..=20).map(|k| k as f64).collect()
}
/// Target gap between body and wall at the end of the dead-end task, and its tolerance (cm).
pub const DEAD_END_TARGET: f64 = 1.5;
pub const DEAD_END_TOLERANCE: f64 = 1.0;
/// Heading tolerance for the look task's final pose is given by the poster:
/// the camera pixel must be on it.
/// Placement noise: uniform ±0.5 cm on the position, ±5° on the heading (§4.1).
pub const PLACEMENT_POSITION: f64 = 0.5;
pub const PLACEMENT_HEADING: f64 = 5.0 * PI / 180.0;

impl Setup {
    pub fn look(offset: f64) -> Self {
        Setup {
            task: Task::Look,
            x: LOOK_START_X + offset,
            y: 0.0,
            heading: 0.0,
            config: PosterConfig::FIG2,
        }
    }
    /// Dead-end task with the body `gap` cm from the wall, facing it.
    pub fn dead_end(gap: f64) -> Self {
        Setup {
            task: Task::DeadEnd,
            x: DEAD_END_X + RADIUS + gap,
            y: 0.0,
            heading: PI,
            config: PosterConfig::FIG2,
        }
    }
    pub fn go_to_room(config: PosterConfig) -> Self {
        Setup {
            task: Task::GoToRoom,
            x: poster_centre(),
            y: 0.0,
            heading: FRAC_PI_2,
            config,
        }
    }
    pub fn complex(start_x: f64, config: PosterConfig) -> Self {
        Setup {
            task: Task::Complex,
            x: start_x,
            y: 0.0,
            heading: 0.0,
            config,
        }
    }

    /// Dead-end task: the nominal gap between body and wall at the start.
    pub fn gap(&self) -> f64 {
        self.x - RADIUS - DEAD_END_X
    }

    pub fn nominal_pose(&self) -> Pose {
        Pose::new(self.x, self.y, self.heading)
    }

    /// The start pose with the placement noise of §4.1.
    pub fn place(&self, rng: &mut impl Rng) -> Pose {
        let p = PLACEMENT_POSITION;
        Pose::new(
            self.x + rng.random_range(-p..=p),
            self.y + rng.random_range(-p..=p),
            wrap_angle(self.heading + rng.random_range(-PLACEMENT_HEADING..=PLACEMENT_HEADING)),
        )
    }

    /// The room the robot must reach (go-to-room and complex tasks).
    pub fn target_room(&self) -> Colour {
        self.config.poster
    }

    /// A short label for tables and legends.
    pub fn label(&self) -> String {
        match self.task {
            Task::Look => format!("start {:.0} cm", self.x),
            Task::DeadEnd => format!("gap {:.1} cm", self.gap()),
            Task::GoToRoom => format!("{}", self.config),
            Task::Complex => format!("start {:.0} cm, {}", self.x, self.config),
        }
    }
}

fn poster_centre() -> f64 {
    (POSTER_X.0 + POSTER_X.1) / 2.0
}

/// The training conditions of §4.2–§4.5, one entry per demonstration to record.
pub fn training_setups(task: Task) -> Vec<Setup> {
    match task {
        Task::Look => vec![Setup::look(0.0); 10],
        Task::DeadEnd => dead_end_training_gaps()
            .into_iter()
            .flat_map(|g| [Setup::dead_end(g); 10])
            .collect(),
        Task::GoToRoom => PosterConfig::ALL
            .iter()
            .flat_map(|&c| [Setup::go_to_room(c); 30])
            .collect(),
        Task::Complex => complex_conditions()
            .into_iter()
            .flat_map(|s| [s; 10])
            .collect(),
    }
}

/// The 12 training conditions of the complex task: 3 starts × 2 backgrounds × 2 posters.
pub fn complex_conditions() -> Vec<Setup> {
    COMPLEX_STARTS
        .iter()
        .flat_map(|&x| PosterConfig::ALL.iter().map(move |&c| Setup::complex(x, c)))
        .collect()
}

/// The test conditions of a task, cycled through by successive trials.
pub fn test_conditions(task: Task) -> Vec<Setup> {
    match task {
        Task::Look => vec![Setup::look(0.0)],
        Task::DeadEnd => dead_end_test_gaps()
            .into_iter()
            .map(Setup::dead_end)
            .collect(),
        Task::GoToRoom => PosterConfig::ALL
            .iter()
            .map(|&c| Setup::go_to_room(c))
            .collect(),
        Task::Complex => complex_conditions(),
    }
}

/// `trials` test setups, cycling through the task's test conditions.
pub fn test_setups(task: Task, trials: usize) -> Vec<Setup> {
    let conditions = test_conditions(task);
    (0..trials)
        .map(|k| conditions[k % conditions.len()])
        .collect()
}

fn gauss(rng: &mut impl Rng, sd: f64) -> f64 {
    Normal::new(0.0, sd).expect("finite sd").sample(rng)
}

/// How far from the intended heading a person ends a spot turn, judged by eye (sd, rad).
const TURN_ERROR: f64 = 5.0 * PI / 180.0;
/// The same when turning to look at the poster, which the person sees and aims at.
const LOOK_TURN_ERROR: f64 = 3.0 * PI / 180.0;

/// The centre line of the corridors running east–west.
const EAST_WEST: Vec2 = Vec2::new(0.0, 0.0);

/// How far from their habitual place a person starts a turn at a landmark (sd, cm).
const TURN_PLACE_SD: f64 = 0.7;
/// How much a person's look at the poster varies around their habit (sd, s).
const LOOK_TIME_SD: f64 = 0.15;

/// A person's delay between "go" and the first stick movement.
fn reaction(person: &Person, rng: &mut impl Rng) -> Manoeuvre {
    Manoeuvre::Wait(person.reaction + rng.random_range(-0.15..0.15))
}

/// How long a person looks at the poster on one run.
fn look(person: &Person, rng: &mut impl Rng) -> Manoeuvre {
    Manoeuvre::Wait(person.look_time + gauss(rng, LOOK_TIME_SD))
}

/// Drive out of the left corridor to the poster, turn left to face it, look for about 2 s.
fn look_at_poster(person: &Person, rng: &mut impl Rng, steps: &mut Vec<Manoeuvre>) {
    let turn_at = poster_centre() + person.turn_bias + gauss(rng, TURN_PLACE_SD);
    steps.push(Manoeuvre::Drive {
        heading: 0.0,
        through: EAST_WEST,
        until: turn_at,
    });
    steps.push(Manoeuvre::Turn(FRAC_PI_2 + gauss(rng, LOOK_TURN_ERROR)));
    steps.push(look(person, rng));
}

/// From facing the poster: turn right, drive along the right corridor and into the room.
fn go_to(room: Colour, person: &Person, rng: &mut impl Rng, steps: &mut Vec<Manoeuvre>) {
    steps.push(Manoeuvre::Turn(gauss(rng, TURN_ERROR)));
    let branch = (BRANCH_X.0 + BRANCH_X.1) / 2.0;
    if room == Colour::Green {
        steps.push(Manoeuvre::Drive {
            heading: 0.0,
            through: EAST_WEST,
            until: branch + person.turn_bias + gauss(rng, TURN_PLACE_SD),
        });
        steps.push(Manoeuvre::Turn(FRAC_PI_2 + gauss(rng, TURN_ERROR)));
        let stop = (GREEN_ROOM.min.y + GREEN_ROOM.max.y) / 2.0 - 1.0 + gauss(rng, 2.0);
        steps.push(Manoeuvre::Drive {
            heading: FRAC_PI_2,
            through: Vec2::new(branch, 0.0),
            until: stop,
        });
    } else {
        let stop = (RED_ROOM.min.x + RED_ROOM.max.x) / 2.0 + gauss(rng, 2.0);
        steps.push(Manoeuvre::Drive {
            heading: 0.0,
            through: EAST_WEST,
            until: stop,
        });
    }
    steps.push(Manoeuvre::Wait(rng.random_range(0.8..1.5)));
}

/// The manoeuvres `person` follows to demonstrate `setup`, with the amounts
/// they vary from run to run drawn from `rng`.
pub fn script(setup: &Setup, person: &Person, rng: &mut impl Rng) -> Vec<Manoeuvre> {
    let mut steps = vec![];
    match setup.task {
        Task::Look => {
            steps.push(reaction(person, rng));
            look_at_poster(person, rng, &mut steps);
        }
        Task::DeadEnd => {
            steps.push(reaction(person, rng));
            let stop = DEAD_END_X + RADIUS + DEAD_END_TARGET + gauss(rng, 0.25);
            steps.push(Manoeuvre::Drive {
                heading: PI,
                through: EAST_WEST,
                until: -stop,
            });
            steps.push(Manoeuvre::Wait(rng.random_range(0.8..1.5)));
        }
        Task::GoToRoom => {
            // already facing the poster: looking at it is the first part
            steps.push(look(person, rng));
            go_to(setup.target_room(), person, rng, &mut steps);
        }
        Task::Complex => {
            steps.push(reaction(person, rng));
            look_at_poster(person, rng, &mut steps);
            go_to(setup.target_room(), person, rng, &mut steps);
        }
    }
    steps
}

/// Classifies how a run of `setup` ended.
pub fn classify(setup: &Setup, maze: &Maze, episode: &Episode) -> Outcome {
    if episode.collided {
        return Outcome::Collision;
    }
    let end = episode.final_pose();
    match setup.task {
        Task::Look => {
            if !LOOK_ZONE.contains(end.position) {
                Outcome::NotInFront
            } else if camera_view(maze, &end).kind != WallKind::Poster {
                Outcome::NotLooking
            } else {
                Outcome::Success
            }
        }
        Task::DeadEnd => {
            let gap = end.position.x - RADIUS - DEAD_END_X;
            if (gap - DEAD_END_TARGET).abs() <= DEAD_END_TOLERANCE {
                Outcome::Success
            } else {
                Outcome::Stopped
            }
        }
        Task::GoToRoom | Task::Complex => match Maze::room_at(end.position) {
            Some(room) if room == setup.target_room() => Outcome::Success,
            Some(_) => Outcome::WrongRoom,
            None => Outcome::Stopped,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demonstrators::{Driver, Teleoperator};
    use crate::episode;
    use crate::sensors::SensorNoise;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn demonstrate(setup: &Setup, seed: u64) -> (Maze, Episode) {
        let maze = Maze::new(setup.config);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let start = setup.place(&mut rng);
        let driver = Driver::for_run(seed as usize, &mut rng);
        let mut op = Teleoperator::new(driver, script(setup, driver.habits(), &mut rng));
        let mut hand = ChaCha8Rng::seed_from_u64(seed ^ 0xabcdef);
        let e = episode::run(
            &maze,
            start,
            &SensorNoise::default(),
            3000,
            &mut rng,
            |_, p| op.decide(p, &mut hand),
        );
        (maze, e)
    }

    #[test]
    fn protocols_have_the_paper_sizes() {
        for task in Task::ALL {
            assert_eq!(
                training_setups(task).len(),
                task.paper_demo_count(),
                "{task}"
            );
        }
        assert_eq!(test_conditions(Task::DeadEnd).len(), 20);
        assert_eq!(complex_conditions().len(), 12);
        let gaps = dead_end_training_gaps();
        assert!((gaps[0] - 6.3).abs() < 1e-12 && (gaps[13] - 19.3).abs() < 1e-9);
        assert!((Setup::dead_end(6.3).x - 10.0).abs() < 1e-12);
    }

    #[test]
    fn demonstrations_succeed_without_touching_walls() {
        // the teleoperators must be good drivers: every demonstration achieves its task
        let mut setups = vec![
            Setup::look(0.0),
            Setup::look(0.0),
            Setup::dead_end(6.3),
            Setup::dead_end(20.3),
        ];
        setups.extend(PosterConfig::ALL.iter().map(|&c| Setup::go_to_room(c)));
        setups.extend(complex_conditions());
        for (k, setup) in setups.iter().enumerate() {
            for seed in 0..3 {
                let (maze, e) = demonstrate(setup, 100 * k as u64 + seed);
                assert!(e.finished, "{} did not finish", setup.label());
                assert_eq!(
                    classify(setup, &maze, &e),
                    Outcome::Success,
                    "{} (seed {seed})",
                    setup.label()
                );
            }
        }
    }

    #[test]
    fn demonstration_lengths_are_those_of_the_paper() {
        // §13 of the spec: complex-task demonstrations are about 300 samples long
        let (_, e) = demonstrate(&Setup::complex(12.0, PosterConfig::FIG2), 7);
        assert!((180..=400).contains(&e.len()), "{} samples", e.len());
    }

    #[test]
    fn outcomes_are_classified_from_the_final_pose() {
        let setup = Setup::go_to_room(PosterConfig::FIG2); // green poster
        let maze = Maze::new(setup.config);
        let ending = |x, y| Episode {
            trace: vec![Pose::new(x, y, 0.0)],
            finished: true,
            ..Default::default()
        };
        assert_eq!(
            classify(&setup, &maze, &ending(113.0, 30.0)),
            Outcome::Success
        );
        assert_eq!(
            classify(&setup, &maze, &ending(133.0, 0.0)),
            Outcome::WrongRoom
        );
        assert_eq!(
            classify(&setup, &maze, &ending(100.0, 0.0)),
            Outcome::Stopped
        );
        let mut hit = ending(113.0, 30.0);
        hit.collided = true;
        assert_eq!(classify(&setup, &maze, &hit), Outcome::Collision);

        let look = Setup::look(0.0);
        let facing = |x, h| Episode {
            trace: vec![Pose::new(x, 0.0, h)],
            finished: true,
            ..Default::default()
        };
        assert_eq!(
            classify(&look, &maze, &facing(60.0, FRAC_PI_2)),
            Outcome::Success
        );
        assert_eq!(
            classify(&look, &maze, &facing(60.0, FRAC_PI_2 + 0.8)),
            Outcome::NotLooking
        );
        assert_eq!(
            classify(&look, &maze, &facing(48.0, FRAC_PI_2)),
            Outcome::NotInFront
        );

        let dead_end = Setup::dead_end(10.0);
        let at = |gap: f64| Episode {
            trace: vec![Pose::new(RADIUS + gap, 0.0, PI)],
            ..Default::default()
        };
        assert_eq!(classify(&dead_end, &maze, &at(1.5)), Outcome::Success);
        assert_eq!(classify(&dead_end, &maze, &at(2.4)), Outcome::Success);
        assert_eq!(classify(&dead_end, &maze, &at(3.0)), Outcome::Stopped);
    }
}
