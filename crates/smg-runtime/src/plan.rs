//! A plan: the 45 future frames one replan produces, in the coordinates the
//! controller plays in, and the checks that keep a bad one off the screen.

use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};
use smg_core::fk::Pose;
use smg_core::frame::BallEstimate;
use smg_core::trajectory::TrajSample;

/// One planned frame.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedFrame {
    /// Body pose.
    pub pose: Pose,
    /// Ball position if the model controls it (w_b > 0).
    pub ball: BallEstimate,
    /// Ball velocity the model predicts, m/s.
    pub ball_velocity: Vec3,
    /// Ball orientation the model predicts.
    pub ball_rotation: Quat,
    /// Control weight w_b.
    pub control_weight: f32,
}

/// Time spent in each part of one replan, milliseconds.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct PlanTimings {
    /// Building and uploading the conditions and noise.
    pub upload_ms: f64,
    /// The trajectory model's forward pass (including reading its output).
    pub tgm_ms: f64,
    /// HFTE blending on the host.
    pub hfte_ms: f64,
    /// Each denoising step, noisiest first.
    pub mdm_steps_ms: Vec<f64>,
    /// Whether each step was guided.
    pub guided: Vec<bool>,
    /// Reading the final motion back and decoding it.
    pub read_ms: f64,
    /// The whole replan.
    pub total_ms: f64,
}

/// The result of one replan.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Index of the frame the first planned frame is for.
    pub first_frame: u64,
    /// The 45 planned frames.
    pub frames: Vec<PlannedFrame>,
    /// The trajectory condition after HFTE, in play coordinates.
    pub trajectory: Vec<TrajSample>,
    /// Where the time went.
    pub timings: PlanTimings,
}

/// Why a plan was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlanRejection {
    /// A NaN or infinity in the model's output.
    #[error("the plan has a non-finite value in frame {0}")]
    NonFinite(usize),
    /// A value far outside anything in the data.
    #[error("the plan explodes at frame {frame}: {what}")]
    Exploding {
        /// Frame index within the plan.
        frame: usize,
        /// What was out of range.
        what: String,
    },
    /// Fewer frames than needed.
    #[error("the plan has {0} frames")]
    TooShort(usize),
}

/// Limits on a plausible plan.
pub const MAX_ROOT_STEP_M: f32 = 0.5;
/// Largest distance of the first planned root from the played one, metres.
pub const MAX_START_OFFSET_M: f32 = 1.0;
/// Highest plausible pelvis, metres.
pub const MAX_ROOT_HEIGHT_M: f32 = 2.5;
/// Farthest a raw output number may be from zero in normalised units.
pub const MAX_NORMALISED: f32 = 1.0e3;

impl Plan {
    /// Checks the plan against NaN/Inf and exploding values: a root that
    /// jumps more than 0.5 m between planned frames (15 m/s), a frame
    /// `start` (the one that is played next) more than [`MAX_START_OFFSET_M`]
    /// from the played root `start_root` (smaller offsets are what
    /// inertialization hides), a pelvis below the ground or above 2.5 m,
    /// or a root more than 30 m from the played root.
    ///
    /// A plan that arrives `start` frames after it was asked for is compared
    /// with the played root at its frame `start`, not its first: the player
    /// has moved on meanwhile (1.6 m in 9 frames at 5.5 m/s).
    pub fn validate(&self, start: usize, start_root: Vec3) -> Result<(), PlanRejection> {
        if self.frames.len() < 2 || start >= self.frames.len() {
            return Err(PlanRejection::TooShort(
                self.frames.len().saturating_sub(start),
            ));
        }
        let mut prev = self.frames[0].pose.root;
        for (i, f) in self.frames.iter().enumerate() {
            let finite = f.pose.root.is_finite()
                && f.pose.rotations.iter().all(|q| q.is_finite())
                && f.ball_velocity.is_finite()
                && f.ball_rotation.is_finite()
                && f.control_weight.is_finite()
                && match f.ball {
                    BallEstimate::Controlled { position } => position.is_finite(),
                    BallEstimate::Free => true,
                };
            if !finite {
                return Err(PlanRejection::NonFinite(i));
            }
            let (step, limit) = if i == start {
                ((f.pose.root - start_root).length(), MAX_START_OFFSET_M)
            } else {
                ((f.pose.root - prev).length(), MAX_ROOT_STEP_M)
            };
            if step > limit {
                return Err(PlanRejection::Exploding {
                    frame: i,
                    what: format!("root moves {step:.2} m in one frame"),
                });
            }
            if f.pose.root.y < 0.0 || f.pose.root.y > MAX_ROOT_HEIGHT_M {
                return Err(PlanRejection::Exploding {
                    frame: i,
                    what: format!("pelvis height {:.2} m", f.pose.root.y),
                });
            }
            if (f.pose.root - start_root).length() > 30.0 {
                return Err(PlanRejection::Exploding {
                    frame: i,
                    what: "root is more than 30 m from the start".into(),
                });
            }
            if f.ball_velocity.length() > 60.0 {
                return Err(PlanRejection::Exploding {
                    frame: i,
                    what: format!("ball speed {:.1} m/s", f.ball_velocity.length()),
                });
            }
            prev = f.pose.root;
        }
        Ok(())
    }
}

/// A plan for tests: `start` moved by `step_m` a frame (no joint moves),
/// its 45 frames `first_step`, `first_step + 1`, … steps from `start`, the
/// ball free.
#[cfg(test)]
pub(crate) fn gliding_plan(
    first_frame: u64,
    start: &Pose,
    step_m: Vec3,
    first_step: usize,
) -> Plan {
    let frames = (first_step..first_step + smg_core::FUTURE_FRAMES)
        .map(|i| {
            let mut pose = start.clone();
            pose.root += step_m * i as f32;
            PlannedFrame {
                pose,
                ball: BallEstimate::Free,
                ball_velocity: Vec3::ZERO,
                ball_rotation: Quat::IDENTITY,
                control_weight: 0.0,
            }
        })
        .collect();
    Plan {
        first_frame,
        frames,
        trajectory: Vec::new(),
        timings: PlanTimings::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_late_plan_is_checked_from_the_frame_it_starts_playing_at() {
        let plan = gliding_plan(0, &Pose::rest(Vec3::new(0.0, 0.95, 0.0)), Vec3::Z * 0.2, 0);
        let ninth = plan.frames[9].pose.root;
        assert_eq!(
            plan.validate(9, ninth),
            Ok(()),
            "where the player is by then"
        );
        assert!(
            matches!(
                plan.validate(0, ninth),
                Err(PlanRejection::Exploding { frame: 0, .. })
            ),
            "1.8 m from where the player is"
        );
        assert!(matches!(
            plan.validate(45, ninth),
            Err(PlanRejection::TooShort(_))
        ));
    }
}
