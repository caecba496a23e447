//! Scripted teleoperators in place of the paper's human drivers.
//!
//! A teleoperator sees the true pose of the robot (as a person watching the
//! rendering does) and moves a joystick: a forward speed and a turn rate,
//! turned into wheel speeds. Each demonstration is driven by a freshly drawn
//! [`Driver`] — cruising speed, turning speed, how sluggish the hand is, how
//! much lateral error is tolerated, how shaky the stick is — following a
//! [`Manoeuvre`] script whose amounts (where to turn, how far, how long to
//! look) the task protocol draws with human-sized variation.

use crate::episode::Decision;
use crate::robot::{wrap_angle, Pose, WheelSpeeds, PERIOD};
use crate::world::Vec2;
use rand::Rng;
use rand_distr::{Distribution, Normal};

/// How one person drives on one run.
#[derive(Clone, Copy, Debug)]
pub struct Driver {
    /// Forward speed when cruising (cm/s).
    pub cruise_speed: f64,
    /// Turn rate of spot turns (rad/s).
    pub turn_rate: f64,
    /// Time constant of the hand on the stick (s).
    pub stick_lag: f64,
    /// Heading correction per cm of lateral error (rad/cm).
    pub steering_gain: f64,
    /// Lateral error that goes uncorrected (cm).
    pub deadband: f64,
    /// Where this person keeps the robot, relative to a corridor's centre line (cm, + = left).
    pub line_offset: f64,
    /// Distance before a stop at which the driver starts braking (cm).
    pub braking_distance: f64,
    /// Standard deviation of the stick's tremor, relative to full deflection.
    pub tremor: f64,
}

impl Driver {
    /// Draws the traits of one demonstration's driver.
    pub fn sample(rng: &mut impl Rng) -> Self {
        let normal = |m: f64, s: f64| Normal::new(m, s).expect("finite sd");
        Driver {
            cruise_speed: normal(6.0, 0.6).sample(rng).clamp(4.5, 7.5),
            turn_rate: normal(1.2, 0.15).sample(rng).clamp(0.8, 1.6),
            stick_lag: rng.random_range(0.15..0.45),
            steering_gain: rng.random_range(0.08..0.16),
            deadband: rng.random_range(0.2..0.6),
            line_offset: normal(0.0, 0.8).sample(rng).clamp(-1.5, 1.5),
            braking_distance: rng.random_range(4.0..8.0),
            tremor: rng.random_range(0.005..0.02),
        }
    }
}

/// One step of a driving script.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Manoeuvre {
    /// Leave the stick centred for this many seconds.
    Wait(f64),
    /// Drive along the line through `through` in direction `heading`, keeping
    /// on it, until the centre has travelled to `until` (measured along the
    /// line from `through`), then stop.
    Drive {
        heading: f64,
        through: Vec2,
        until: f64,
    },
    /// Turn on the spot to this absolute heading.
    Turn(f64),
}

/// Largest heading correction the driver makes to get back on the line (rad).
const MAX_CORRECTION: f64 = 0.3;
/// Heading error (rad) at which a spot turn starts slowing down.
const TURN_SLOWDOWN: f64 = 0.35;
/// Heading error (rad) at which a spot turn is considered done.
const TURN_DONE: f64 = 0.03;

/// A teleoperator working through a script.
#[derive(Clone, Debug)]
pub struct Teleoperator {
    driver: Driver,
    script: Vec<Manoeuvre>,
    current: usize,
    elapsed: f64,
    stick: (f64, f64),
    tremor: (f64, f64),
}

impl Teleoperator {
    pub fn new(driver: Driver, script: Vec<Manoeuvre>) -> Self {
        Teleoperator {
            driver,
            script,
            current: 0,
            elapsed: 0.0,
            stick: (0.0, 0.0),
            tremor: (0.0, 0.0),
        }
    }

    pub fn driver(&self) -> &Driver {
        &self.driver
    }

    /// The next command given the true pose; `Decision::Stop` when the script is done.
    pub fn decide(&mut self, pose: &Pose, rng: &mut impl Rng) -> Decision {
        let target = loop {
            let Some(&m) = self.script.get(self.current) else {
                return Decision::Stop;
            };
            match self.target(m, pose) {
                Some(t) => break t,
                None => {
                    self.current += 1;
                    self.elapsed = 0.0;
                }
            }
        };
        self.elapsed += PERIOD;
        if target == (0.0, 0.0) {
            // a released joystick springs back to the centre at once
            self.stick = (0.0, 0.0);
            self.tremor = (0.0, 0.0);
            return Decision::Drive(WheelSpeeds::default());
        }
        // the hand follows the intended deflection with a lag, and shakes a little
        let k = PERIOD / (self.driver.stick_lag + PERIOD);
        self.stick.0 += (target.0 - self.stick.0) * k;
        self.stick.1 += (target.1 - self.stick.1) * k;
        let shake = Normal::new(0.0, self.driver.tremor).expect("finite sd");
        self.tremor.0 = 0.8 * self.tremor.0 + shake.sample(rng);
        self.tremor.1 = 0.8 * self.tremor.1 + shake.sample(rng);
        let (v, w) = (
            self.stick.0 * (1.0 + self.tremor.0),
            self.stick.1 + self.tremor.1,
        );
        Decision::Drive(WheelSpeeds::from_twist(v, w).clamped())
    }

    /// Intended (forward speed, turn rate) for manoeuvre `m`, or None when it is complete.
    fn target(&self, m: Manoeuvre, pose: &Pose) -> Option<(f64, f64)> {
        let d = &self.driver;
        match m {
            Manoeuvre::Wait(duration) => (self.elapsed + 1e-9 < duration).then_some((0.0, 0.0)),
            Manoeuvre::Drive {
                heading,
                through,
                until,
            } => {
                let dir = Vec2::from_angle(heading);
                let left = Vec2::from_angle(heading + std::f64::consts::FRAC_PI_2);
                let offset = pose.position - through;
                let remaining = until - offset.dot(dir);
                if remaining <= 0.0 {
                    return None;
                }
                let lateral = offset.dot(left) - d.line_offset;
                let excess = lateral.signum() * (lateral.abs() - d.deadband).max(0.0);
                let wanted =
                    heading - (d.steering_gain * excess).clamp(-MAX_CORRECTION, MAX_CORRECTION);
                let w = (2.0 * wrap_angle(wanted - pose.heading)).clamp(-1.0, 1.0);
                let v = d.cruise_speed * (remaining / d.braking_distance).clamp(0.12, 1.0);
                Some((v, w))
            }
            Manoeuvre::Turn(heading) => {
                let error = wrap_angle(heading - pose.heading);
                if error.abs() < TURN_DONE {
                    return None;
                }
                Some((
                    0.0,
                    error.signum() * d.turn_rate * (error.abs() / TURN_SLOWDOWN).clamp(0.25, 1.0),
                ))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode;
    use crate::sensors::SensorNoise;
    use crate::world::{Maze, PosterConfig};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use std::f64::consts::FRAC_PI_2;

    fn drive(script: Vec<Manoeuvre>, start: Pose, seed: u64) -> episode::Episode {
        let maze = Maze::new(PosterConfig::FIG2);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut op = Teleoperator::new(Driver::sample(&mut rng), script);
        let mut driver_rng = ChaCha8Rng::seed_from_u64(seed + 1000);
        episode::run(
            &maze,
            start,
            &SensorNoise::default(),
            2000,
            &mut rng,
            |_, pose| op.decide(pose, &mut driver_rng),
        )
    }

    #[test]
    fn drives_to_the_stop_point_along_the_corridor() {
        for seed in 0..10 {
            let script = vec![
                Manoeuvre::Wait(0.5),
                Manoeuvre::Drive {
                    heading: 0.0,
                    through: Vec2::new(0.0, 0.0),
                    until: 30.0,
                },
                Manoeuvre::Wait(1.0),
            ];
            let e = drive(script, Pose::new(10.0, 0.4, 0.05), seed);
            assert!(e.finished && !e.collided);
            let end = e.final_pose();
            assert!(
                (end.position.x - 30.0).abs() < 1.0,
                "seed {seed}: stopped at {:?}",
                end.position
            );
            assert!(end.position.y.abs() < 1.5);
            // still at the end: the last second of commands is zero
            assert!(e
                .commands
                .iter()
                .rev()
                .take(5)
                .all(|c| c.left == 0.0 && c.right == 0.0));
        }
    }

    #[test]
    fn turns_on_the_spot_by_the_scripted_amount() {
        for seed in 0..10 {
            let e = drive(
                vec![Manoeuvre::Turn(FRAC_PI_2), Manoeuvre::Wait(0.5)],
                Pose::new(60.0, 0.0, 0.0),
                seed,
            );
            let end = e.final_pose();
            assert!(
                wrap_angle(end.heading - FRAC_PI_2).abs() < 0.12,
                "seed {seed}: heading {}",
                end.heading
            );
            assert!((end.position - Vec2::new(60.0, 0.0)).norm() < 0.5);
        }
    }
}
