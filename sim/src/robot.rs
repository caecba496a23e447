//! A differential-drive robot the size of an e-puck: kinematics, wheel noise
//! and contact with the walls.

use crate::world::{Maze, Vec2};
use rand::Rng;
use std::f64::consts::PI;

/// Body radius (cm): the e-puck is 7.4 cm in diameter.
pub const RADIUS: f64 = 3.7;
/// Distance between the two wheels (cm).
pub const AXLE: f64 = 5.1;
/// Largest wheel speed (cm/s), in either direction.
pub const MAX_WHEEL_SPEED: f64 = 12.8;
/// The control period (s): sensors are read and a command applied at 10 Hz.
pub const PERIOD: f64 = 0.1;
/// Integration sub-steps per control period.
const SUBSTEPS: usize = 10;

/// Position (cm) and heading (rad) of the robot's centre.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Pose {
    pub position: Vec2,
    pub heading: f64,
}

impl Pose {
    pub fn new(x: f64, y: f64, heading: f64) -> Self {
        Pose {
            position: Vec2::new(x, y),
            heading,
        }
    }
}

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let mut a = a.rem_euclid(2.0 * PI);
    if a > PI {
        a -= 2.0 * PI;
    }
    a
}

/// Wheel speeds (cm/s).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct WheelSpeeds {
    pub left: f64,
    pub right: f64,
}

impl WheelSpeeds {
    /// Wheel speeds for a forward speed `v` (cm/s) and a turn rate `omega` (rad/s).
    pub fn from_twist(v: f64, omega: f64) -> Self {
        WheelSpeeds {
            left: v - omega * AXLE / 2.0,
            right: v + omega * AXLE / 2.0,
        }
    }
    pub fn clamped(self) -> Self {
        WheelSpeeds {
            left: self.left.clamp(-MAX_WHEEL_SPEED, MAX_WHEEL_SPEED),
            right: self.right.clamp(-MAX_WHEEL_SPEED, MAX_WHEEL_SPEED),
        }
    }
}

/// The simulated robot.
#[derive(Clone, Debug)]
pub struct Robot {
    pub pose: Pose,
    /// Relative amplitude of the wheel-speed noise, drawn uniformly in ±`wheel_noise` per wheel and period.
    pub wheel_noise: f64,
    /// Whether the body has touched a wall since the robot was placed.
    pub collided: bool,
}

impl Robot {
    /// Default relative wheel noise (±5 %).
    pub const WHEEL_NOISE: f64 = 0.05;

    pub fn new(pose: Pose) -> Self {
        Robot {
            pose,
            wheel_noise: Self::WHEEL_NOISE,
            collided: false,
        }
    }

    /// Applies the wheel command for one control period, with noise on each
    /// wheel, and returns whether the body touched a wall during it. A body
    /// pushing into a wall is stopped at the wall and slides along it. As in
    /// Enki's differential-drive robots, the noise multiplies the commanded
    /// speed and the result is then limited to the top speed, so a wheel
    /// commanded at full speed can only be slowed by the noise.
    pub fn drive(&mut self, maze: &Maze, command: WheelSpeeds, rng: &mut impl Rng) -> bool {
        let n = self.wheel_noise;
        let mut noisy = |speed: f64| {
            (speed * (1.0 + rng.random_range(-n..=n))).clamp(-MAX_WHEEL_SPEED, MAX_WHEEL_SPEED)
        };
        let left = noisy(command.left);
        let right = noisy(command.right);
        let dt = PERIOD / SUBSTEPS as f64;
        let mut touched = false;
        for _ in 0..SUBSTEPS {
            self.pose = integrate(self.pose, left, right, dt);
            touched |= self.resolve_contacts(maze);
        }
        self.collided |= touched;
        touched
    }

    /// Pushes the body out of every wall it overlaps; true if it overlapped one.
    fn resolve_contacts(&mut self, maze: &Maze) -> bool {
        let mut touched = false;
        for _ in 0..3 {
            let mut moved = false;
            for wall in maze.walls() {
                let p = self.pose.position;
                let away = p - wall.closest_point(p);
                let d = away.norm();
                if d < RADIUS {
                    touched = true;
                    moved = true;
                    let normal = if d > 1e-12 {
                        away * (1.0 / d)
                    } else {
                        Vec2::from_angle(self.pose.heading + PI)
                    };
                    self.pose.position = p + normal * (RADIUS - d + 1e-9);
                }
            }
            if !moved {
                break;
            }
        }
        touched
    }
}

/// Exact differential-drive motion for `dt` seconds at constant wheel speeds.
pub fn integrate(pose: Pose, left: f64, right: f64, dt: f64) -> Pose {
    let v = (left + right) / 2.0;
    let omega = (right - left) / AXLE;
    let h = pose.heading;
    let (dx, dy) = if omega.abs() < 1e-9 {
        (v * dt * h.cos(), v * dt * h.sin())
    } else {
        let r = v / omega;
        let h1 = h + omega * dt;
        (r * (h1.sin() - h.sin()), -r * (h1.cos() - h.cos()))
    };
    Pose {
        position: pose.position + Vec2::new(dx, dy),
        heading: wrap_angle(h + omega * dt),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::PosterConfig;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn straight_and_spot_turn_kinematics() {
        let p = integrate(Pose::new(10.0, 0.0, 0.0), 5.0, 5.0, 2.0);
        assert!((p.position.x - 20.0).abs() < 1e-12 && p.position.y.abs() < 1e-12);
        // spot turn: wheels ±w turn at 2w/AXLE rad/s without moving the centre
        let w = AXLE * FRAC_PI_2 / 2.0; // a quarter turn in one second
        let p = integrate(Pose::new(10.0, 0.0, 0.0), -w, w, 1.0);
        assert!((p.heading - FRAC_PI_2).abs() < 1e-12);
        assert!((p.position.x - 10.0).abs() < 1e-12 && p.position.y.abs() < 1e-12);
        // arc: a half circle of radius r ends 2r to the left
        let (r, v) = (10.0, 5.0);
        let omega = v / r;
        let s = WheelSpeeds::from_twist(v, omega);
        let p = integrate(Pose::new(0.0, 0.0, 0.0), s.left, s.right, PI / omega);
        assert!(p.position.x.abs() < 1e-9 && (p.position.y - 2.0 * r).abs() < 1e-9);
    }

    #[test]
    fn wrap_angle_range() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-FRAC_PI_2 - 2.0 * PI) + FRAC_PI_2).abs() < 1e-12);
        assert_eq!(wrap_angle(0.0), 0.0);
    }

    #[test]
    fn driving_into_the_dead_end_collides_and_stops_at_the_wall() {
        let maze = Maze::new(PosterConfig::FIG2);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut robot = Robot::new(Pose::new(10.0, 0.0, PI));
        let forward = WheelSpeeds {
            left: 8.0,
            right: 8.0,
        };
        // 6.3 cm of clearance: no contact during the first 0.5 s (at most 4.2 cm)
        for _ in 0..5 {
            assert!(!robot.drive(&maze, forward, &mut rng));
        }
        for _ in 0..20 {
            robot.drive(&maze, forward, &mut rng);
        }
        assert!(robot.collided);
        // the body rests against the wall, not through it
        assert!(
            (robot.pose.position.x - RADIUS).abs() < 1e-6,
            "x = {}",
            robot.pose.position.x
        );
        assert!(maze.clearance(robot.pose.position) >= RADIUS - 1e-6);
    }

    #[test]
    fn centred_robot_never_touches_the_corridor() {
        let maze = Maze::new(PosterConfig::FIG2);
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut robot = Robot::new(Pose::new(8.0, 0.0, 0.0));
        robot.wheel_noise = 0.0;
        for _ in 0..30 {
            assert!(!robot.drive(
                &maze,
                WheelSpeeds {
                    left: 10.0,
                    right: 10.0
                },
                &mut rng
            ));
        }
        assert!((robot.pose.position.x - 38.0).abs() < 1e-9);
    }

    #[test]
    fn full_speed_is_only_slowed_by_the_noise() {
        let maze = Maze::new(PosterConfig::FIG2);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let full = WheelSpeeds {
            left: MAX_WHEEL_SPEED,
            right: MAX_WHEEL_SPEED,
        };
        let (mut slower, mut at_top) = (0, 0);
        for _ in 0..200 {
            let mut robot = Robot::new(Pose::new(8.0, 0.0, 0.0));
            robot.drive(&maze, full, &mut rng);
            let dx = robot.pose.position.x - 8.0;
            let top = MAX_WHEEL_SPEED * PERIOD;
            assert!(dx <= top + 1e-9 && dx >= 0.95 * top - 1e-9, "{dx}");
            if dx < top - 1e-9 {
                slower += 1;
            } else {
                at_top += 1;
            }
        }
        // each wheel keeps its top speed when its noise is positive (a quarter of the draws for both)
        assert!(
            slower > 100 && at_top > 20,
            "{slower} slower, {at_top} at top speed"
        );
    }

    #[test]
    fn commands_are_limited_and_noise_is_bounded() {
        let maze = Maze::new(PosterConfig::FIG2);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..100 {
            let mut robot = Robot::new(Pose::new(8.0, 0.0, 0.0));
            robot.drive(
                &maze,
                WheelSpeeds {
                    left: 100.0,
                    right: 100.0,
                },
                &mut rng,
            );
            // far beyond the limit, the noise cannot bring it back below
            let dx = robot.pose.position.x - 8.0;
            assert!((dx - MAX_WHEEL_SPEED * PERIOD).abs() < 1e-9, "{dx}");
            let mut robot = Robot::new(Pose::new(8.0, 0.0, 0.0));
            robot.drive(
                &maze,
                WheelSpeeds {
                    left: 6.0,
                    right: 6.0,
                },
                &mut rng,
            );
            let dx = robot.pose.position.x - 8.0;
            assert!((0.57 - 1e-9..=0.63 + 1e-9).contains(&dx), "{dx}");
        }
    }
}
