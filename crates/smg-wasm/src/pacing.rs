//! Pacing of the replans in a page: how many denoising steps a replan takes
//! and how many frames it covers, chosen from how long replans take, so that
//! the inference worker keeps up with 30 fps playback and leaves CPU time to
//! the renderer on a slow machine (software WebGL shares the cores with it).
//!
//! Steps halve (8 → 4 → 2) when the median replan takes more than
//! [`Pacing::busy`] of the time its base interval plays for, and double back
//! when a replan with twice the steps (predicted from the share of the
//! denoising steps in a replan) would take under [`Pacing::idle`] of it;
//! the respaced schedules score as well
//! as the trained one (docs/results.md, Table 3). When the steps are at their
//! floor (or pinned), the interval k grows instead, so that a replan takes at
//! most [`Pacing::busy`] of the frames its predecessor covers.

use smg_core::FPS;

/// How many steps and frames the next replans use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pace {
    /// Denoising steps per replan.
    pub steps: usize,
    /// Frames per plan (k).
    pub replan_every: usize,
}

/// How long the recent replans took.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// Median of a whole replan, ms.
    pub median_ms: f64,
    /// Share of the denoising steps in it (0–1); the rest (trajectory model,
    /// reads, decoding) does not grow with the steps.
    pub step_share: f64,
    /// Replans timed.
    pub samples: usize,
}

/// The pacing policy of a session.
#[derive(Clone, Debug, PartialEq)]
pub struct Pacing {
    /// The interval the user asked for (frames); k never goes below it.
    pub base_k: usize,
    /// The longest interval (frames).
    pub max_k: usize,
    /// Steps the model was trained with (the most a replan takes).
    pub trained_steps: usize,
    /// The fewest steps a replan takes.
    pub min_steps: usize,
    /// Whether the steps adapt (off when the user pinned them).
    pub adaptive_steps: bool,
    /// Whether k adapts.
    pub adaptive_k: bool,
    /// Fraction of the base interval's play time above which steps halve.
    pub busy: f64,
    /// Predicted fraction (with twice the steps) below which they double.
    pub idle: f64,
    /// Replans timed with the current steps before the steps change again.
    pub settle: usize,
}

impl Pacing {
    /// The policy for `base_k` frames per plan and a model trained with `trained_steps`.
    pub fn new(
        base_k: usize,
        trained_steps: usize,
        adaptive_steps: bool,
        adaptive_k: bool,
    ) -> Self {
        Pacing {
            base_k,
            max_k: 40,
            trained_steps,
            min_steps: 2.min(trained_steps),
            adaptive_steps,
            adaptive_k,
            busy: 0.7,
            idle: 0.55,
            settle: 3,
        }
    }

    /// The pace after a replan: `timing` is the median over the replans timed at `current.steps`.
    pub fn next(&self, current: Pace, timing: Timing) -> Pace {
        let frame_ms = 1000.0 / FPS as f64;
        let median_ms = timing.median_ms;
        if self.adaptive_steps && timing.samples >= self.settle {
            let play_ms = self.base_k as f64 * frame_ms;
            let duty = median_ms / play_ms;
            let doubled = median_ms * (1.0 + timing.step_share.clamp(0.0, 1.0));
            let steps = if duty > self.busy && current.steps > self.min_steps {
                (current.steps / 2).max(self.min_steps)
            } else if doubled / play_ms < self.idle && current.steps < self.trained_steps {
                (current.steps * 2).min(self.trained_steps)
            } else {
                current.steps
            };
            if steps != current.steps {
                // The median was timed with the old steps: keep k until the new ones are timed.
                return Pace {
                    steps,
                    replan_every: current.replan_every,
                };
            }
        }
        let replan_every = if self.adaptive_k {
            ((median_ms / (self.busy * frame_ms)).ceil() as usize)
                .clamp(self.base_k, self.max_k.max(self.base_k))
        } else {
            current.replan_every
        };
        Pace {
            steps: current.steps,
            replan_every,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const START: Pace = Pace {
        steps: 8,
        replan_every: 15,
    };

    fn timed(median_ms: f64, samples: usize) -> Timing {
        Timing {
            median_ms,
            step_share: 0.8,
            samples,
        }
    }

    #[test]
    fn a_fast_machine_keeps_the_trained_steps_and_interval() {
        let p = Pacing::new(15, 8, true, true);
        assert_eq!(p.next(START, timed(120.0, 10)), START);
    }

    #[test]
    fn slow_replans_halve_the_steps_down_to_the_floor() {
        let p = Pacing::new(15, 8, true, true);
        let a = p.next(START, timed(600.0, 5));
        assert_eq!(
            a,
            Pace {
                steps: 4,
                replan_every: 15
            }
        );
        let b = p.next(a, timed(400.0, 5));
        assert_eq!(b.steps, 2);
        // At the floor, k grows instead: 900 ms / 0.7 = 1286 ms = 39 frames.
        let c = p.next(b, timed(900.0, 5));
        assert_eq!(
            c,
            Pace {
                steps: 2,
                replan_every: 39
            }
        );
    }

    #[test]
    fn fast_replans_at_few_steps_double_them_back() {
        let p = Pacing::new(15, 8, true, true);
        assert_eq!(
            p.next(
                Pace {
                    steps: 2,
                    replan_every: 20
                },
                timed(100.0, 5)
            )
            .steps,
            4
        );
        assert_eq!(
            p.next(
                Pace {
                    steps: 4,
                    replan_every: 15
                },
                timed(100.0, 5)
            )
            .steps,
            8
        );
        // 200 ms at 4 steps would be about 360 ms at 8: over 55 % of the 500 ms interval, so stay.
        assert_eq!(
            p.next(
                Pace {
                    steps: 4,
                    replan_every: 15
                },
                timed(200.0, 5)
            )
            .steps,
            4
        );
    }

    #[test]
    fn the_steps_wait_for_enough_timed_replans() {
        let p = Pacing::new(15, 8, true, true);
        assert_eq!(p.next(START, timed(900.0, 2)).steps, 8);
    }

    #[test]
    fn pinned_steps_never_change_but_k_still_adapts() {
        let p = Pacing::new(15, 8, false, true);
        assert_eq!(
            p.next(START, timed(900.0, 10)),
            Pace {
                steps: 8,
                replan_every: 39
            }
        );
        let fixed = Pacing::new(15, 8, false, false);
        assert_eq!(fixed.next(START, timed(900.0, 10)), START);
    }

    #[test]
    fn the_interval_never_drops_below_the_users() {
        let p = Pacing::new(30, 8, false, true);
        assert_eq!(
            p.next(
                Pace {
                    steps: 8,
                    replan_every: 30
                },
                timed(10.0, 10)
            )
            .replan_every,
            30
        );
    }
}
