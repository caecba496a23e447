//! A go-to-room trial for the analyses' tests.

use crate::episode::Episode;
use crate::robot::Pose;
use crate::run::trial::Trial;
use crate::tasks::{Outcome, Setup};
use crate::world::PosterConfig;
use std::f64::consts::FRAC_PI_2;

/// A go-to-room trial that faces the poster at `x`, turns east and enters
/// the right corridor with `heading` degrees.
pub(crate) fn trial(x: f64, heading: f64, outcome: Outcome) -> Trial {
    let h = heading.to_radians();
    Trial {
        setup: Setup::go_to_room(PosterConfig::FIG2),
        episode: Episode {
            trace: vec![
                Pose::new(x, 0.0, FRAC_PI_2),
                Pose::new(x, 0.0, h),
                Pose::new(79.0, 0.1, h),
                Pose::new(81.0, 0.3, h),
            ],
            ..Default::default()
        },
        outcome,
        target_mass: vec![],
        memory: None,
        effective_demos: vec![],
    }
}
