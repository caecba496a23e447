//! The lost detector (SPEC §16): the mean surprise of the last `lost_window` steps that
//! had readings, against a threshold, with hysteresis.

use crate::params::{Params, MAX_LOST_WINDOW};

/// The detector's state: a ring of the last surprises and whether the replay is lost.
/// A [`Replay`](crate::Replay) holds one and feeds it each step's surprise; on its own it
/// finds the same states from a sequence of surprises. Its buffer is allocated by
/// [`LostDetector::new`]; an update allocates nothing.
///
/// ```
/// let params = btr::Params { lost_threshold: Some(2.0), lost_window: 2, ..Default::default() };
/// let mut detector = btr::LostDetector::new(&params);
/// for s in [1.0, 3.5] { detector.update(s); }
/// assert!(detector.lost() && detector.statistic() == 2.25);
/// detector.update(0.0); // S = 1.75 > 2 − 1: still lost (hysteresis)
/// assert!(detector.lost());
/// detector.update(0.0);
/// assert!(!detector.lost());
/// ```
#[derive(Clone, Debug)]
pub struct LostDetector {
    /// s_t of the last steps with readings, oldest overwritten first.
    ring: Vec<f64>,
    /// Where the next surprise goes.
    next: usize,
    /// Surprises held (at most the ring's length).
    held: usize,
    /// The windowed mean S_t (0 while the window holds nothing).
    statistic: f64,
    threshold: Option<f64>,
    hysteresis: f64,
    lost: bool,
}

impl LostDetector {
    /// A detector with `params`' threshold, window and hysteresis: empty, tracking (a
    /// window outside [1, MAX_LOST_WINDOW], which validation refuses, is taken to the
    /// nearest end).
    pub fn new(params: &Params) -> LostDetector {
        LostDetector {
            ring: vec![0.0; params.lost_window.clamp(1, MAX_LOST_WINDOW)],
            next: 0,
            held: 0,
            statistic: 0.0,
            threshold: params.lost_threshold,
            hysteresis: params.lost_hysteresis,
            lost: false,
        }
    }

    /// Back to the state of a new replay: an empty window, tracking.
    pub fn reset(&mut self) {
        self.next = 0;
        self.held = 0;
        self.statistic = 0.0;
        self.lost = false;
    }

    /// Takes the surprise of a step with at least one reading (SPEC §16):
    /// S_t = mean of the last W surprises; lost once the window is full and S_t > h,
    /// tracking again once S_t ≤ h − hysteresis. A surprise that is not finite (a
    /// replay's never is) is ignored.
    pub fn update(&mut self, surprise: f64) {
        if !surprise.is_finite() {
            return;
        }
        let w = self.ring.len();
        self.ring[self.next] = surprise;
        self.next = (self.next + 1) % w;
        self.held = (self.held + 1).min(w);
        // Summed afresh (W ≤ MAX_LOST_WINDOW): no drift from a running sum.
        self.statistic = self.ring[..self.held].iter().sum::<f64>() / self.held as f64;
        let Some(h) = self.threshold else {
            return;
        };
        self.lost = if self.lost {
            self.statistic > h - self.hysteresis
        } else {
            self.held == w && self.statistic > h
        };
    }

    /// S_t, nats: the mean of the surprises held (0 before any).
    pub fn statistic(&self) -> f64 {
        self.statistic
    }

    /// Whether the replay is lost.
    pub fn lost(&self) -> bool {
        self.lost
    }

    /// Whether the window holds `lost_window` surprises (the detector decides only then).
    pub fn full(&self) -> bool {
        self.held == self.ring.len()
    }
}
