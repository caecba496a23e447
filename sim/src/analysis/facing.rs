//! Facing the poster: where the replays turned to the poster, and how they
//! ended by that place.

use crate::analysis::stats::mean_sd;
use crate::run::trial::Trial;
use crate::tasks::{Outcome, Task};
use serde::Serialize;
use std::collections::BTreeMap;

/// Where the replays faced the poster: mean and standard deviation of the
/// position along the corridor (cm) and of the heading (degrees) at the
/// greatest heading reached before leaving the wider area. For the tasks that
/// turn to the poster after a drive (look, complex); `None` otherwise.
#[derive(Clone, Debug, Serialize)]
pub struct LookPose {
    pub trials: usize,
    pub x_mean: f64,
    pub x_sd: f64,
    pub heading_mean_deg: f64,
    pub heading_sd_deg: f64,
    /// Outcome counts by where the replay faced the poster, in 4 cm bands of
    /// x around the poster's centre.
    pub by_position: Vec<FacingBand>,
}

/// The replays that faced the poster within one band of x, and how they ended.
#[derive(Clone, Debug, Serialize)]
pub struct FacingBand {
    /// The band, relative to the poster's centre (cm); open-ended at the ends.
    pub from_cm: Option<f64>,
    pub to_cm: Option<f64>,
    pub trials: usize,
    pub counts: BTreeMap<&'static str, usize>,
}

/// Edges of the bands of [`FacingBand`], relative to the poster's centre (cm).
const FACING_BAND_EDGES: [f64; 3] = [-4.0, 0.0, 4.0];

impl LookPose {
    pub fn of(task: Task, trials: &[Trial]) -> Option<LookPose> {
        if !matches!(task, Task::Look | Task::Complex) {
            return None;
        }
        // (x, heading, outcome) where each replay faced the poster
        let poses: Vec<(f64, f64, Outcome)> = trials
            .iter()
            .filter_map(|t| {
                facing_the_poster(&t.episode.trace)
                    .map(|p| (p.position.x, p.heading.to_degrees(), t.outcome))
            })
            .collect();
        if poses.is_empty() {
            return None;
        }
        let (x_mean, x_sd) = mean_sd(poses.iter().map(|p| p.0));
        let (heading_mean_deg, heading_sd_deg) = mean_sd(poses.iter().map(|p| p.1));
        let centre = (crate::world::POSTER_X.0 + crate::world::POSTER_X.1) / 2.0;
        let edges: Vec<Option<f64>> = std::iter::once(None)
            .chain(FACING_BAND_EDGES.iter().map(|e| Some(*e)))
            .chain(std::iter::once(None))
            .collect();
        let by_position = edges
            .windows(2)
            .map(|w| {
                let (from, to) = (w[0], w[1]);
                let inside = |x: f64| {
                    let d = x - centre;
                    from.is_none_or(|f| d >= f) && to.is_none_or(|t| d < t)
                };
                let mut counts: BTreeMap<&'static str, usize> =
                    task.outcomes().iter().map(|o| (o.name(), 0)).collect();
                let mut n = 0;
                for p in poses.iter().filter(|p| inside(p.0)) {
                    n += 1;
                    *counts.entry(p.2.name()).or_insert(0) += 1;
                }
                FacingBand {
                    from_cm: from,
                    to_cm: to,
                    trials: n,
                    counts,
                }
            })
            .collect();
        Some(LookPose {
            trials: poses.len(),
            x_mean,
            x_sd,
            heading_mean_deg,
            heading_sd_deg,
            by_position,
        })
    }

    pub fn line(&self) -> String {
        let bands: Vec<String> = self
            .by_position
            .iter()
            .map(|b| {
                let band = match (b.from_cm, b.to_cm) {
                    (None, Some(t)) => format!("< {t:+}"),
                    (Some(f), None) => format!(">= {f:+}"),
                    (Some(f), Some(t)) => format!("{f:+}..{t:+}"),
                    (None, None) => "all".to_string(),
                };
                let success = b.counts.get("success").copied().unwrap_or(0);
                format!("{band} cm: {success} of {}", b.trials)
            })
            .collect();
        format!(
            "facing the poster ({} runs): x {:.1} ± {:.1} cm, heading {:.1} ± {:.1}° (mean ± sd); \
             successes by x from the poster's centre: {}\n",
            self.trials,
            self.x_mean,
            self.x_sd,
            self.heading_mean_deg,
            self.heading_sd_deg,
            bands.join(", ")
        )
    }
}

/// The pose of greatest heading before the robot leaves the wider area: where
/// a replay faced the poster.
pub(crate) fn facing_the_poster(trace: &[crate::robot::Pose]) -> Option<crate::robot::Pose> {
    trace
        .iter()
        .take_while(|p| p.position.x <= crate::world::AREA_EAST)
        .max_by(|a, b| a.heading.total_cmp(&b.heading))
        .copied()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::test_trial::trial;

    #[test]
    fn facing_bands_count_each_replay_once() {
        let trials = [
            trial(50.0, 0.0, Outcome::Collision),
            trial(57.0, 0.0, Outcome::Success),
            trial(60.0, 0.0, Outcome::Success),
            trial(63.9, 0.0, Outcome::WrongRoom),
            trial(64.0, 0.0, Outcome::Success),
        ];
        let l = LookPose::of(Task::Complex, &trials).unwrap();
        let per_band: Vec<usize> = l.by_position.iter().map(|b| b.trials).collect();
        assert_eq!(per_band, [1, 1, 2, 1]);
        assert_eq!(l.by_position[2].counts["success"], 1);
        assert_eq!(l.by_position[2].counts["wrong_room"], 1);
        assert_eq!(l.by_position[0].counts["collision"], 1);
        assert!(l.line().contains("+0..+4 cm: 1 of 2"));
        assert!(LookPose::of(Task::GoToRoom, &trials).is_none());
    }
}
