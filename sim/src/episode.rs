//! One run of the robot in the maze, at the 10 Hz control rate: read the
//! sensors, ask the controller (a teleoperator or a replay) for wheel speeds,
//! drive for one period. Recording and replay go through this same loop.

use crate::robot::{Pose, Robot, WheelSpeeds};
use crate::sensors::{self, SensorNoise};
use crate::world::Maze;
use rand::Rng;

/// Everything that happened during one run, sample by sample.
#[derive(Clone, Debug, Default)]
pub struct Episode {
    /// Sensor readings, one row per period (channel order of `sensors::channel_names`).
    pub sensors: Vec<Vec<f64>>,
    /// Wheel commands sent in each period, after the reading of the same index.
    pub commands: Vec<WheelSpeeds>,
    /// True pose at each reading, then the final pose (one more than readings).
    pub trace: Vec<Pose>,
    /// Whether the body touched a wall.
    pub collided: bool,
    /// The pose at the end of the period in which the body first touched a wall.
    pub first_contact: Option<Pose>,
    /// The index of that period (of its reading).
    pub first_contact_step: Option<usize>,
    /// Whether the controller ended the run itself (false: the step limit was reached).
    pub finished: bool,
}

impl Episode {
    pub fn final_pose(&self) -> Pose {
        *self.trace.last().expect("an episode has a start pose")
    }
    pub fn len(&self) -> usize {
        self.sensors.len()
    }
    pub fn is_empty(&self) -> bool {
        self.sensors.is_empty()
    }
}

/// What a controller decides after a reading.
pub enum Decision {
    /// Send this command for the next period.
    Drive(WheelSpeeds),
    /// Send this last command for the next period, then stop the run.
    Last(WheelSpeeds),
    /// Stop the run now, without a command for this reading.
    Stop,
}

/// Something that happens to a run from outside: the robot carried away, a new wall,
/// a sensor that fails (the lost study's injections). Both hooks do nothing by default.
pub trait Disturbance {
    /// Before the reading of period `step`: may move the robot or change the maze.
    fn world(&mut self, _step: usize, _robot: &mut Robot, _maze: &mut Maze) {}
    /// After the reading of period `step` is taken: may change what the controller gets.
    fn reading(&mut self, _step: usize, _reading: &mut [f64]) {}
}

/// No disturbance: the run as recorded and replayed.
pub struct Undisturbed;

impl Disturbance for Undisturbed {}

/// Runs `controller` on a robot placed at `start` until it stops or `max_steps` periods have passed.
/// The controller receives the noisy sensor vector and the true pose (which only teleoperators look at).
pub fn run<F, R>(
    maze: &Maze,
    start: Pose,
    noise: &SensorNoise,
    max_steps: usize,
    rng: &mut R,
    controller: F,
) -> Episode
where
    F: FnMut(&[f64], &Pose) -> Decision,
    R: Rng,
{
    run_disturbed(
        maze,
        start,
        noise,
        max_steps,
        rng,
        controller,
        &mut Undisturbed,
    )
    .0
}

/// [`run`] with `disturbance` acting on the robot, the maze and the readings; also gives
/// the maze as the run left it.
pub fn run_disturbed<F, R>(
    maze: &Maze,
    start: Pose,
    noise: &SensorNoise,
    max_steps: usize,
    rng: &mut R,
    mut controller: F,
    disturbance: &mut impl Disturbance,
) -> (Episode, Maze)
where
    F: FnMut(&[f64], &Pose) -> Decision,
    R: Rng,
{
    let mut maze = maze.clone();
    let mut robot = Robot::new(start);
    let mut episode = Episode {
        trace: vec![start],
        ..Default::default()
    };
    for step in 0..max_steps {
        disturbance.world(step, &mut robot, &mut maze);
        // the pose at this reading, also when the robot was carried away
        *episode
            .trace
            .last_mut()
            .expect("an episode has a start pose") = robot.pose;
        let mut reading = sensors::read(&maze, &robot.pose, noise, rng);
        disturbance.reading(step, &mut reading);
        let (command, last) = match controller(&reading, &robot.pose) {
            Decision::Drive(c) => (c, false),
            Decision::Last(c) => (c, true),
            Decision::Stop => {
                episode.finished = true;
                break;
            }
        };
        episode.sensors.push(reading);
        episode.commands.push(command);
        if robot.drive(&maze, command, rng) && episode.first_contact.is_none() {
            episode.first_contact = Some(robot.pose);
            episode.first_contact_step = Some(step);
        }
        episode.trace.push(robot.pose);
        if last {
            episode.finished = true;
            break;
        }
    }
    episode.collided = robot.collided;
    (episode, maze)
}
