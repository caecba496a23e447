//! Faults injected into a replay at a chosen period, for the lost study: the robot
//! carried to a pose no demonstration visited, a new wall across the way ahead, a
//! proximeter stuck at a value the demonstrations show, the camera stuck at red or
//! green. Each fault draws its choices from its own random stream, so that a run with
//! a fault and its clean twin (same trial stream) are the same up to the fault.

use crate::episode::Disturbance;
use crate::robot::{wrap_angle, Pose, Robot, RADIUS};
use crate::run::record::Recording;
use crate::sensors::{redness, PROXIMETERS};
use crate::world::{
    Colour, Maze, Rect, Vec2, Wall, WallKind, AREA_EAST, AREA_NORTH, AREA_WEST, BRANCH_X,
    CORRIDOR_HALF_WIDTH, DEAD_END_X, GREEN_ROOM, GREEN_ROOM_SOUTH, RED_ROOM,
};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::f64::consts::PI;

/// The four faults.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Fault {
    /// The robot is lifted and put down at a pose no demonstration visited.
    Kidnapped,
    /// A wall appears across the way ahead of the robot.
    NewWall,
    /// One proximeter reports a constant from then on.
    ProximeterStuck,
    /// The camera reports red or green from then on.
    CameraStuck,
}

impl Fault {
    pub const ALL: [Fault; 4] = [
        Fault::Kidnapped,
        Fault::NewWall,
        Fault::ProximeterStuck,
        Fault::CameraStuck,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Fault::Kidnapped => "kidnapped",
            Fault::NewWall => "new_wall",
            Fault::ProximeterStuck => "proximeter_stuck",
            Fault::CameraStuck => "camera_stuck",
        }
    }
}

/// A pose counts as visited by a demonstration when one of its recorded poses is this
/// close in position (cm) …
pub const VISITED_DISTANCE: f64 = 10.0;
/// … and in heading (rad).
pub const VISITED_HEADING: f64 = PI / 4.0;
/// Least clearance of a kidnapped robot's centre to every wall (cm): its body clear by 1 cm.
pub const KIDNAP_CLEARANCE: f64 = RADIUS + 1.0;
/// How far ahead of the robot's centre the new wall's middle is put (cm): 8.3 cm ahead
/// of its front, beyond the proximeters' 5 cm, so the robot first drives towards it.
pub const WALL_AHEAD: f64 = 12.0;
/// The new wall's length (cm): across a corridor, with 2 cm into each side wall.
pub const WALL_LENGTH: f64 = 2.0 * CORRIDOR_HALF_WIDTH + 4.0;
/// A stuck proximeter's value differs from its true reading at the fault by at least
/// this much (cm; 4 σ of the proximeter channels): the proximeter is drawn among those
/// for which the demonstrations show such a value, and the value among those values.
pub const STUCK_MARGIN: f64 = 2.0;

/// The floor of the maze as rectangles, for drawing kidnapped poses.
const FLOOR: [Rect; 6] = [
    Rect::new(
        DEAD_END_X,
        -CORRIDOR_HALF_WIDTH,
        AREA_WEST,
        CORRIDOR_HALF_WIDTH,
    ),
    Rect::new(AREA_WEST, -CORRIDOR_HALF_WIDTH, AREA_EAST, AREA_NORTH),
    Rect::new(
        AREA_EAST,
        -CORRIDOR_HALF_WIDTH,
        RED_ROOM.min.x,
        CORRIDOR_HALF_WIDTH,
    ),
    Rect::new(
        BRANCH_X.0,
        CORRIDOR_HALF_WIDTH,
        BRANCH_X.1,
        GREEN_ROOM_SOUTH,
    ),
    GREEN_ROOM,
    RED_ROOM,
];

/// What the faults draw from: the demonstrations' poses and sensor values.
#[derive(Clone, Debug)]
pub struct Sources {
    /// Every recorded pose of every demonstration.
    poses: Vec<Pose>,
    /// Per proximeter, every value the demonstrations recorded.
    proximeter_values: Vec<Vec<f64>>,
}

impl Sources {
    pub fn of(recordings: &[Recording]) -> Sources {
        let poses = recordings
            .iter()
            .flat_map(|r| r.episode.trace.iter().copied())
            .collect();
        let proximeter_values = (0..PROXIMETERS.len())
            .map(|k| {
                recordings
                    .iter()
                    .flat_map(|r| r.episode.sensors.iter().map(move |row| row[k]))
                    .collect()
            })
            .collect();
        Sources {
            poses,
            proximeter_values,
        }
    }

    /// Whether a demonstration went through `pose` (within the distances above).
    pub fn visited(&self, pose: &Pose) -> bool {
        self.poses.iter().any(|p| {
            (p.position - pose.position).norm() < VISITED_DISTANCE
                && wrap_angle(p.heading - pose.heading).abs() < VISITED_HEADING
        })
    }

    /// A pose on the maze's floor, clear of the walls, that no demonstration visited:
    /// position uniform over the floor, heading uniform, drawn until one qualifies
    /// (`None` after 10,000 draws).
    pub fn unvisited_pose(&self, maze: &Maze, rng: &mut impl Rng) -> Option<Pose> {
        let areas: Vec<f64> = FLOOR
            .iter()
            .map(|r| (r.max.x - r.min.x) * (r.max.y - r.min.y))
            .collect();
        let total: f64 = areas.iter().sum();
        for _ in 0..10_000 {
            let mut pick = rng.random_range(0.0..total);
            let rect = FLOOR
                .iter()
                .zip(&areas)
                .find(|(_, &a)| {
                    pick -= a;
                    pick < 0.0
                })
                .map_or(&FLOOR[FLOOR.len() - 1], |(r, _)| r);
            let position = Vec2::new(
                rng.random_range(rect.min.x..rect.max.x),
                rng.random_range(rect.min.y..rect.max.y),
            );
            let pose = Pose {
                position,
                heading: rng.random_range(-PI..PI),
            };
            if maze.clearance(position) >= KIDNAP_CLEARANCE && !self.visited(&pose) {
                return Some(pose);
            }
        }
        None
    }
}

/// What a fault did when it struck, for the study's records.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "fault", rename_all = "snake_case")]
pub enum Struck {
    Kidnapped {
        from: [f64; 3],
        to: [f64; 3],
    },
    NewWall {
        a: [f64; 2],
        b: [f64; 2],
    },
    ProximeterStuck {
        sensor: &'static str,
        value: f64,
        was: f64,
    },
    CameraStuck {
        colour: Colour,
        value: f64,
        was: f64,
    },
    /// No unvisited pose was found: the robot was left where it was.
    NoPose,
}

/// One fault, due at period `at`, as a [`Disturbance`] of a run.
pub struct Injection<'a> {
    pub fault: Fault,
    pub at: usize,
    sources: &'a Sources,
    rng: ChaCha8Rng,
    /// The sensor and the value it is stuck at, once the fault has struck.
    stuck: Option<(usize, f64)>,
    /// What happened, once it has.
    pub struck: Option<Struck>,
}

impl<'a> Injection<'a> {
    /// `fault` at period `at`, its choices drawn from `rng` (a stream of its own).
    pub fn new(fault: Fault, at: usize, sources: &'a Sources, rng: ChaCha8Rng) -> Self {
        Injection {
            fault,
            at,
            sources,
            rng,
            stuck: None,
            struck: None,
        }
    }
}

fn pose_array(p: &Pose) -> [f64; 3] {
    [p.position.x, p.position.y, p.heading]
}

impl Disturbance for Injection<'_> {
    fn world(&mut self, step: usize, robot: &mut Robot, maze: &mut Maze) {
        if step != self.at {
            return;
        }
        match self.fault {
            Fault::Kidnapped => {
                let from = robot.pose;
                self.struck = Some(match self.sources.unvisited_pose(maze, &mut self.rng) {
                    Some(to) => {
                        robot.pose = to;
                        Struck::Kidnapped {
                            from: pose_array(&from),
                            to: pose_array(&to),
                        }
                    }
                    None => Struck::NoPose,
                });
            }
            Fault::NewWall => {
                let ahead = Vec2::from_angle(robot.pose.heading);
                let across = Vec2::new(-ahead.y, ahead.x);
                let middle = robot.pose.position + ahead * WALL_AHEAD;
                let (a, b) = (
                    middle + across * (WALL_LENGTH / 2.0),
                    middle + across * (-WALL_LENGTH / 2.0),
                );
                maze.add_wall(Wall {
                    a,
                    b,
                    colour: Colour::Grey,
                    kind: WallKind::Plain,
                });
                self.struck = Some(Struck::NewWall {
                    a: [a.x, a.y],
                    b: [b.x, b.y],
                });
            }
            Fault::ProximeterStuck | Fault::CameraStuck => {}
        }
    }

    fn reading(&mut self, step: usize, reading: &mut [f64]) {
        if step == self.at {
            match self.fault {
                Fault::ProximeterStuck => {
                    // a proximeter, and a value the demonstrations show for it, that
                    // differ from its reading now by STUCK_MARGIN; if none does, the
                    // proximeter and value that differ most
                    let apart = |k: usize| -> Vec<f64> {
                        let values = &self.sources.proximeter_values[k];
                        values
                            .iter()
                            .copied()
                            .filter(|v| (v - reading[k]).abs() >= STUCK_MARGIN)
                            .collect()
                    };
                    let able: Vec<usize> = (0..PROXIMETERS.len())
                        .filter(|&k| !apart(k).is_empty())
                        .collect();
                    let (k, value) = if able.is_empty() {
                        let farthest = |k: usize| {
                            let values = &self.sources.proximeter_values[k];
                            let far = |v: &&f64| (**v - reading[k]).abs();
                            let v = values.iter().max_by(|a, b| far(a).total_cmp(&far(b)));
                            (k, *v.unwrap_or(&reading[k]))
                        };
                        (0..PROXIMETERS.len())
                            .map(farthest)
                            .max_by(|a, b| {
                                (a.1 - reading[a.0])
                                    .abs()
                                    .total_cmp(&(b.1 - reading[b.0]).abs())
                            })
                            .expect("six proximeters")
                    } else {
                        let k = able[self.rng.random_range(0..able.len())];
                        let pool = apart(k);
                        (k, pool[self.rng.random_range(0..pool.len())])
                    };
                    let was = reading[k];
                    self.stuck = Some((k, value));
                    self.struck = Some(Struck::ProximeterStuck {
                        sensor: PROXIMETERS[k].name,
                        value,
                        was,
                    });
                }
                Fault::CameraStuck => {
                    let k = PROXIMETERS.len();
                    let was = reading[k];
                    // the colour the camera is not seeing: red on a greenish view, else green
                    let (red, green) = (redness(Colour::Red.rgb()), redness(Colour::Green.rgb()));
                    let (colour, value) = if (was - red).abs() > (was - green).abs() {
                        (Colour::Red, red)
                    } else {
                        (Colour::Green, green)
                    };
                    self.stuck = Some((k, value));
                    self.struck = Some(Struck::CameraStuck { colour, value, was });
                }
                Fault::Kidnapped | Fault::NewWall => {}
            }
        }
        if let Some((k, value)) = self.stuck {
            reading[k] = value;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode;
    use crate::run::streams::{stream_rng, Stream};
    use crate::sensors::SensorNoise;
    use crate::tasks::{Setup, Task};
    use crate::world::PosterConfig;

    fn sources() -> Sources {
        Sources::of(&crate::run::record::record_setups(
            &[Setup::look(0.0), Setup::look(0.0)],
            1,
        ))
    }

    #[test]
    fn kidnapped_poses_are_clear_and_unvisited() {
        let sources = sources();
        let maze = Maze::new(PosterConfig::FIG2);
        for k in 0..50 {
            let pose = sources
                .unvisited_pose(&maze, &mut stream_rng(3, Stream::Inject, k))
                .expect("the maze has room");
            assert!(maze.clearance(pose.position) >= KIDNAP_CLEARANCE);
            assert!(!sources.visited(&pose));
            assert!(FLOOR.iter().any(|r| r.contains(pose.position)));
        }
        // a recorded pose is visited
        assert!(sources.visited(&sources.poses[7]));
    }

    /// Runs a robot driving straight ahead with `fault` at period 5.
    fn straight(fault: Fault, sources: &Sources) -> (episode::Episode, Injection<'_>) {
        let setup = Setup::look(0.0);
        assert_eq!(setup.task, Task::Look);
        let maze = Maze::new(setup.config);
        let mut rng = stream_rng(1, Stream::Evaluate, 0);
        let mut injection = Injection::new(fault, 5, sources, stream_rng(1, Stream::Inject, 0));
        let (episode, _) = episode::run_disturbed(
            &maze,
            setup.nominal_pose(),
            &SensorNoise::default(),
            30,
            &mut rng,
            |_, _| {
                episode::Decision::Drive(crate::robot::WheelSpeeds {
                    left: 5.0,
                    right: 5.0,
                })
            },
            &mut injection,
        );
        (episode, injection)
    }

    #[test]
    fn each_fault_strikes_at_its_period_and_the_run_is_the_same_before() {
        let sources = sources();
        let (clean, _) = straight(Fault::CameraStuck, &sources);
        for fault in Fault::ALL {
            let (run, injection) = straight(fault, &sources);
            assert_eq!(run.sensors[..5], clean.sensors[..5], "{fault:?}");
            let struck = injection.struck.clone().expect("it struck");
            match (fault, struck) {
                (Fault::Kidnapped, Struck::Kidnapped { to, .. }) => {
                    assert_eq!(pose_array(&run.trace[5]), to, "carried before the reading");
                }
                (Fault::NewWall, Struck::NewWall { .. }) => {
                    // the robot drives into it: its front proximeters see it
                    let front = |e: &episode::Episode, t: usize| e.sensors[t][0];
                    assert!(front(&run, 29) < front(&clean, 29) - 1.0 || run.collided);
                }
                (Fault::ProximeterStuck, Struck::ProximeterStuck { sensor, value, .. }) => {
                    let k = PROXIMETERS.iter().position(|p| p.name == sensor).unwrap();
                    assert!(run.sensors[5..].iter().all(|row| row[k] == value));
                    assert!(sources.proximeter_values[k].contains(&value));
                    assert!((value - run.sensors[4][k]).abs() > 0.0);
                }
                (Fault::CameraStuck, Struck::CameraStuck { value, was, .. }) => {
                    assert!(run.sensors[5..].iter().all(|row| row[6] == value));
                    assert!((value - was).abs() > 0.2);
                }
                (fault, struck) => panic!("{fault:?} struck as {struck:?}"),
            }
        }
    }
}
