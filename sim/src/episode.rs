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

/// Runs `controller` on a robot placed at `start` until it stops or `max_steps` periods have passed.
/// The controller receives the noisy sensor vector and the true pose (which only teleoperators look at).
pub fn run<F, R>(
    maze: &Maze,
    start: Pose,
    noise: &SensorNoise,
    max_steps: usize,
    rng: &mut R,
    mut controller: F,
) -> Episode
where
    F: FnMut(&[f64], &Pose) -> Decision,
    R: Rng,
{
    let mut robot = Robot::new(start);
    let mut episode = Episode {
        trace: vec![start],
        ..Default::default()
    };
    for _ in 0..max_steps {
        let reading = sensors::read(maze, &robot.pose, noise, rng);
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
        if robot.drive(maze, command, rng) && episode.first_contact.is_none() {
            episode.first_contact = Some(robot.pose);
        }
        episode.trace.push(robot.pose);
        if last {
            episode.finished = true;
            break;
        }
    }
    episode.collided = robot.collided;
    episode
}
