//! Scripted teleoperators in place of the paper's human drivers.
//!
//! The paper's demonstrations were driven by two people (its authors) with a
//! joypad, watching a real-time rendering (§4.1). A teleoperator here sees the
//! true pose of the robot (as a person watching the rendering does) and moves
//! the two axes of a joypad: forward and turn, mixed into wheel speeds. Each
//! demonstration is driven by one of two [`Person`]s, alternately; a person
//! keeps their habits from run to run (a routine over 120 runs) and varies a
//! little around them ([`Driver::for_run`]). The joypad has a dead zone around
//! its centre, like every gamepad driver applies (ROS `joy`: 5 %), so a hand
//! that holds the stick straight sends exactly straight commands, and a stick
//! pushed to its rim sends the full wheel speed.

use crate::episode::Decision;
use crate::robot::{wrap_angle, Pose, WheelSpeeds, AXLE, MAX_WHEEL_SPEED, PERIOD};
use crate::world::Vec2;
use rand::Rng;
use rand_distr::{Distribution, Normal};

/// The joypad's dead zone: an axis deflected less than this (fraction of its
/// travel) reads zero.
pub const JOYPAD_DEAD_ZONE: f64 = 0.05;

/// The habits of one of the two people who drove the demonstrations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Person {
    /// Spot-turn rate this person turns at (rad/s), i.e. how far they push the turn axis.
    pub turn_rate: f64,
    /// Time constant of the hand on the stick (s).
    pub stick_lag: f64,
    /// Heading correction per cm of lateral error (rad/cm).
    pub steering_gain: f64,
    /// Lateral error that goes uncorrected (cm).
    pub deadband: f64,
    /// Where this person keeps the robot, relative to a corridor's centre line (cm, + = left).
    pub line_offset: f64,
    /// Distance before a stop at which the person starts braking (cm).
    pub braking_distance: f64,
    /// Standard deviation of the stick's tremor, relative to full deflection.
    pub tremor: f64,
    /// Delay between "go" and the first stick movement (s).
    pub reaction: f64,
    /// Where this person starts a turn relative to the landmark they turn at (cm, + = later).
    pub turn_bias: f64,
    /// How long this person looks at the poster (s); the paper asks for about 2 s.
    pub look_time: f64,
}

impl Person {
    /// The two drivers. Their habits differ by amounts two people driving the
    /// same robot plausibly differ by; they were set from that, not from replay results.
    pub const BOTH: [Person; 2] = [
        Person {
            turn_rate: 1.4,
            stick_lag: 0.2,
            steering_gain: 0.12,
            deadband: 0.4,
            line_offset: 0.4,
            braking_distance: 5.0,
            tremor: 0.01,
            reaction: 0.5,
            turn_bias: 0.5,
            look_time: 2.0,
        },
        Person {
            turn_rate: 1.2,
            stick_lag: 0.3,
            steering_gain: 0.1,
            deadband: 0.5,
            line_offset: -0.4,
            braking_distance: 6.5,
            tremor: 0.015,
            reaction: 0.7,
            turn_bias: -0.5,
            look_time: 2.2,
        },
    ];
}

/// How one person drives on one run: their habits with this run's small variations.
#[derive(Clone, Copy, Debug)]
pub struct Driver {
    /// Who drives (index into [`Person::BOTH`]).
    pub person: usize,
    /// This run's habits: the person's, with turn rate, stick lag, line and
    /// braking distance varied a little.
    pub run: Person,
}

impl Driver {
    /// Person `person` (0 or 1) on one run: their habits, varied a little.
    pub fn for_run(person: usize, rng: &mut impl Rng) -> Self {
        let p = Person::BOTH[person % Person::BOTH.len()];
        let normal = |m: f64, s: f64| Normal::new(m, s).expect("finite sd");
        let mut run = p;
        run.turn_rate = p.turn_rate * normal(1.0, 0.05).sample(rng).clamp(0.85, 1.15);
        run.stick_lag = p.stick_lag * rng.random_range(0.8..1.2);
        run.line_offset = p.line_offset + normal(0.0, 0.3).sample(rng).clamp(-0.6, 0.6);
        run.braking_distance = p.braking_distance * rng.random_range(0.85..1.15);
        Driver {
            person: person % Person::BOTH.len(),
            run,
        }
    }

    /// The person's habits, as they are from run to run.
    pub fn habits(&self) -> &'static Person {
        &Person::BOTH[self.person]
    }
}

/// The joypad: an axis value in [−1, 1] with the dead zone applied.
pub fn joypad_axis(deflection: f64) -> f64 {
    let a = deflection.clamp(-1.0, 1.0);
    if a.abs() < JOYPAD_DEAD_ZONE {
        0.0
    } else {
        a
    }
}

/// Wheel speeds for the joypad's forward and turn axes: full forward is the
/// e-puck's top speed on both wheels, the turn axis adds to one wheel and
/// takes from the other, and each wheel is limited to the top speed.
pub fn joypad_wheels(forward: f64, turn: f64) -> WheelSpeeds {
    let (f, t) = (joypad_axis(forward), joypad_axis(turn));
    WheelSpeeds {
        left: MAX_WHEEL_SPEED * (f - t),
        right: MAX_WHEEL_SPEED * (f + t),
    }
    .clamped()
}

/// The turn-axis deflection giving a spot-turn rate of `omega` rad/s.
fn turn_deflection(omega: f64) -> f64 {
    omega * AXLE / (2.0 * MAX_WHEEL_SPEED)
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
/// Turn rate the driver asks for per radian of heading error while driving (1/s).
const HEADING_GAIN: f64 = 4.0;
/// Largest turn rate asked for while driving (rad/s).
const MAX_DRIVE_TURN: f64 = 1.5;
/// Heading error (rad) at which a spot turn starts slowing down.
const TURN_SLOWDOWN: f64 = 0.35;
/// Heading error (rad) at which a spot turn is considered done.
const TURN_DONE: f64 = 0.03;
/// Slowest forward deflection while braking towards a stop.
const CREEP: f64 = 0.12;

/// A teleoperator working through a script.
#[derive(Clone, Debug)]
pub struct Teleoperator {
    driver: Driver,
    script: Vec<Manoeuvre>,
    current: usize,
    elapsed: f64,
    /// The hand's deflection of the (forward, turn) axes.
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
        let k = PERIOD / (self.driver.run.stick_lag + PERIOD);
        self.stick.0 += (target.0 - self.stick.0) * k;
        self.stick.1 += (target.1 - self.stick.1) * k;
        let shake = Normal::new(0.0, self.driver.run.tremor).expect("finite sd");
        self.tremor.0 = 0.8 * self.tremor.0 + shake.sample(rng);
        self.tremor.1 = 0.8 * self.tremor.1 + shake.sample(rng);
        // a stick pushed fully forward rests against the rim and does not shake
        let forward = if target.0 >= 1.0 && self.stick.0 > 1.0 - 2.0 * JOYPAD_DEAD_ZONE {
            1.0
        } else {
            self.stick.0 + self.tremor.0
        };
        let turn = self.stick.1 + self.tremor.1;
        Decision::Drive(joypad_wheels(forward, turn))
    }

    /// Intended (forward, turn) deflections for manoeuvre `m`, or None when it is complete.
    fn target(&self, m: Manoeuvre, pose: &Pose) -> Option<(f64, f64)> {
        let d = &self.driver.run;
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
                let w = (HEADING_GAIN * wrap_angle(wanted - pose.heading))
                    .clamp(-MAX_DRIVE_TURN, MAX_DRIVE_TURN);
                // full stick when cruising, easing off over the braking distance
                let v = (remaining / d.braking_distance).clamp(CREEP, 1.0);
                Some((v, turn_deflection(w)))
            }
            Manoeuvre::Turn(heading) => {
                let error = wrap_angle(heading - pose.heading);
                if error.abs() < TURN_DONE {
                    return None;
                }
                // slowing down near the target, but always out of the dead zone
                let deflection = (turn_deflection(d.turn_rate)
                    * (error.abs() / TURN_SLOWDOWN).clamp(0.25, 1.0))
                .max(2.0 * JOYPAD_DEAD_ZONE);
                Some((0.0, error.signum() * deflection))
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
        let mut op = Teleoperator::new(Driver::for_run(seed as usize, &mut rng), script);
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
    fn joypad_dead_zone_and_full_stick() {
        // inside the dead zone an axis reads zero; beyond the rim it stays at 1
        assert_eq!(joypad_axis(0.04), 0.0);
        assert_eq!(joypad_axis(-0.049), 0.0);
        assert_eq!(joypad_axis(0.06), 0.06);
        assert_eq!(joypad_axis(1.3), 1.0);
        // full forward with a shaky thumb on the turn axis: both wheels at top speed
        let w = joypad_wheels(1.0, 0.03);
        assert_eq!((w.left, w.right), (MAX_WHEEL_SPEED, MAX_WHEEL_SPEED));
        // a correction at full speed slows the inner wheel, the outer one stays at the limit
        let w = joypad_wheels(1.0, 0.2);
        assert_eq!(w.right, MAX_WHEEL_SPEED);
        assert!((w.left - 0.8 * MAX_WHEEL_SPEED).abs() < 1e-12);
        // a spot turn
        let w = joypad_wheels(0.0, -0.25);
        assert!(
            (w.left - 0.25 * MAX_WHEEL_SPEED).abs() < 1e-12 && (w.right + w.left).abs() < 1e-12
        );
    }

    #[test]
    fn aligned_driving_is_exactly_straight_at_full_speed() {
        let e = drive(
            vec![Manoeuvre::Drive {
                heading: 0.0,
                through: Vec2::new(0.0, Person::BOTH[0].line_offset),
                until: 60.0,
            }],
            Pose::new(10.0, Person::BOTH[0].line_offset, 0.0),
            0,
        );
        let full = e
            .commands
            .iter()
            .filter(|c| c.left == MAX_WHEEL_SPEED && c.right == MAX_WHEEL_SPEED)
            .count();
        // after the hand has pushed the stick to the rim, most periods are full speed straight ahead
        assert!(
            full * 2 > e.commands.len(),
            "{full} of {}",
            e.commands.len()
        );
    }

    #[test]
    fn each_person_keeps_their_habits() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for k in 0..20 {
            let d = Driver::for_run(k, &mut rng);
            let p = Person::BOTH[k % 2];
            assert_eq!(d.person, k % 2);
            assert_eq!(d.habits(), &p);
            assert!((d.run.turn_rate / p.turn_rate - 1.0).abs() <= 0.15 + 1e-12);
            assert!((d.run.line_offset - p.line_offset).abs() <= 0.6 + 1e-12);
            assert_eq!(
                (d.run.steering_gain, d.run.deadband),
                (p.steering_gain, p.deadband)
            );
        }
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
