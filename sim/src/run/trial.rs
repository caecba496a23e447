//! The record of one trial (a replay by btr or by another controller): what
//! every analysis and picture reads.

use crate::episode::Episode;
use crate::run::poster::Memory;
use crate::tasks::{Outcome, Setup};

/// One replay's result.
#[derive(Clone, Debug)]
pub struct Trial {
    pub setup: Setup,
    pub episode: Episode,
    pub outcome: Outcome,
    /// For a task with a poster: the mass on the target room's demonstrations
    /// after each reading, and where it was lost ([`Memory`]).
    pub target_mass: Vec<f64>,
    pub memory: Option<Memory>,
    /// The effective number of demonstrations 1/Σ p(I = i)² after each reading:
    /// 1 when one demonstration carries all the mass, N when all carry the same.
    pub effective_demos: Vec<f64>,
}
