//! Entering the right corridor: the lateral position and heading on entering,
//! and how the heading follows where the replay faced the poster.

use crate::analysis::facing::facing_the_poster;
use crate::analysis::stats::mean_sd;
use crate::run::poster;
use crate::run::trial::Trial;
use crate::tasks::Task;
use serde::Serialize;

/// How the replays entered the right corridor (go-to-room and complex): mean
/// and standard deviation of the lateral position (cm, + = north) and of the
/// heading (degrees, + = to the left, towards the north wall) on first
/// crossing x = 80, and how that heading follows the position along the
/// corridor where the replay faced the poster.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct CorridorEntry {
    pub trials: usize,
    pub y_mean: f64,
    pub y_sd: f64,
    pub heading_mean_deg: f64,
    pub heading_sd_deg: f64,
    /// Least-squares slope of the heading against the x where the replay
    /// faced the poster (degrees per cm); `None` if that x did not vary.
    pub heading_per_facing_cm: Option<f64>,
    /// Correlation of the heading with the x where the replay faced the poster.
    pub heading_facing_correlation: Option<f64>,
}

impl CorridorEntry {
    pub fn of(task: Task, trials: &[Trial]) -> Option<CorridorEntry> {
        if !poster::applies(task) {
            return None;
        }
        let x = crate::world::AREA_EAST;
        // (x where it faced the poster, y and heading on entering)
        let entries: Vec<(f64, f64, f64)> = trials
            .iter()
            .filter_map(|t| {
                let facing = facing_the_poster(&t.episode.trace)?;
                t.episode
                    .trace
                    .windows(2)
                    .find(|w| w[0].position.x < x && w[1].position.x >= x)
                    .map(|w| {
                        (
                            facing.position.x,
                            w[1].position.y,
                            w[1].heading.to_degrees(),
                        )
                    })
            })
            .collect();
        if entries.is_empty() {
            return None;
        }
        let (facing_mean, facing_sd) = mean_sd(entries.iter().map(|e| e.0));
        let (y_mean, y_sd) = mean_sd(entries.iter().map(|e| e.1));
        let (heading_mean_deg, heading_sd_deg) = mean_sd(entries.iter().map(|e| e.2));
        let n = entries.len() as f64;
        let covariance = entries
            .iter()
            .map(|e| (e.0 - facing_mean) * (e.2 - heading_mean_deg))
            .sum::<f64>()
            / n;
        let spread = facing_sd > 1e-9;
        Some(CorridorEntry {
            trials: entries.len(),
            y_mean,
            y_sd,
            heading_mean_deg,
            heading_sd_deg,
            heading_per_facing_cm: spread.then(|| covariance / (facing_sd * facing_sd)),
            heading_facing_correlation: (spread && heading_sd_deg > 1e-9)
                .then(|| covariance / (facing_sd * heading_sd_deg)),
        })
    }

    pub fn line(&self) -> String {
        let follows = match (self.heading_per_facing_cm, self.heading_facing_correlation) {
            (Some(slope), Some(r)) => {
                format!(", against the x where it faced the poster: {slope:+.2}°/cm (r = {r:.2})")
            }
            _ => String::new(),
        };
        format!(
            "entering the right corridor ({} runs): y {:+.2} ± {:.2} cm, heading {:+.1} ± {:.1}° (mean ± sd){follows}\n",
            self.trials, self.y_mean, self.y_sd, self.heading_mean_deg, self.heading_sd_deg
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::test_trial::trial;
    use crate::tasks::Outcome;

    #[test]
    fn corridor_entry_heading_follows_where_the_poster_was_faced() {
        // heading = 2 × (x − 60): slope 2°/cm, correlation 1
        let trials: Vec<Trial> = [58.0, 60.0, 62.0, 63.0]
            .iter()
            .map(|&x| trial(x, 2.0 * (x - 60.0), Outcome::Success))
            .collect();
        let e = CorridorEntry::of(Task::GoToRoom, &trials).unwrap();
        assert_eq!(e.trials, 4);
        assert!((e.heading_per_facing_cm.unwrap() - 2.0).abs() < 1e-9);
        assert!((e.heading_facing_correlation.unwrap() - 1.0).abs() < 1e-9);
        assert!((e.y_mean - 0.3).abs() < 1e-12 && e.y_sd < 1e-12);
        assert!(e.line().contains("+2.00°/cm (r = 1.00)"));
        // all faced it at the same place: no slope to give
        let same: Vec<Trial> = [1.0, 3.0]
            .iter()
            .map(|&h| trial(60.0, h, Outcome::Success))
            .collect();
        let e = CorridorEntry::of(Task::GoToRoom, &same).unwrap();
        assert!(e.heading_per_facing_cm.is_none() && e.heading_facing_correlation.is_none());
        assert!(CorridorEntry::of(Task::Look, &same).is_none());
    }
}
