//! Contact guidance (paper §3.3): the contact loss on a predicted motion,
//! its gradient, and the DSG step that moves a denoising step against it.
//!
//! Contact loss of a predicted future x̂0 (45 frames, reference coordinates):
//! * ball position b from the inverse of the control-weight encoding,
//!   b = root + b′ / w_b, on frames where w_b ≥ 0.05 (else not used);
//! * ĉ_b = 𝟙(‖b_a‖ > τ_a), b_a the second difference of b × 30² (m/s²);
//! * per foot joint j (ankles and toes), d_j = ‖f_j − b‖ · (1 + (w_d − 1)·c_g^j),
//!   c_g^j the official ground-contact rule, so a lifted foot is preferred;
//! * d = min_j d_j; L = Σ_i d^i · 𝟙(d^i > τ_d) · ĉ_b^i.
//!   (The paper's 𝟙/(𝟙 + δ) factor is this indicator up to δ.)
//!
//! [`device`] (burn autodiff) and [`host`] (a hand-written backward, for the
//! packed CPU engine) compute the same loss and step; [`schedule`] picks the steps.

pub mod device;
pub mod host;
pub mod schedule;

use serde::{Deserialize, Serialize};
use smg_core::skeleton::joint;
use smg_core::ContactThresholds;

pub use schedule::GuidanceSchedule;

/// The foot joints that may touch the ball: the ankles, then the toes.
pub const FOOT_JOINTS: [usize; 4] = [joint::L_ANKLE, joint::R_ANKLE, joint::L_FOOT, joint::R_FOOT];

/// Whether contact guidance moves number `c` of a frame (of 168). It leaves
/// the pelvis's rotation (joint 0's 6D, which turns the whole body) and the
/// root position alone: the path and the heading are the trajectory's (HFTE's),
/// and letting the contact loss turn the pelvis raised the rollouts'
/// trajectory error from 3.7° to 4.7° (docs/results.md).
pub fn guided_number(c: usize) -> bool {
    !(c < 6 || (smg_core::frame::ROOT_POS..smg_core::frame::ROOT_POS + 3).contains(&c))
}

/// Frames whose |b'_xz| is below this, m, are not guided: b' ≈ 0 is a free
/// ball (or one exactly under the root), and the near-side decoding would put it at the root.
pub const MIN_GUIDED_OFFSET_M: f32 = 0.02;

/// [`FOOT_JOINTS`]' ground-height limits, m ([`ContactThresholds`]' ankle and foot heights).
pub fn foot_ground_limits_m() -> [f32; 4] {
    let t = ContactThresholds::default();
    let (a, f) = (t.ankle_height_m, t.foot_height_m);
    [a, a, f, f]
}

/// Which gradient drives the guided step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GradientVariant {
    /// ∇ of L(x̂0(x_t)) with respect to x_t, through the network (the paper's text).
    ThroughNetwork,
    /// ∇ of L(x̂0) with respect to x̂0: FK and the loss only (the official code).
    PredictedX0,
}

impl std::str::FromStr for GradientVariant {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "xt" | "through-network" => Ok(GradientVariant::ThroughNetwork),
            "x0" | "predicted-x0" => Ok(GradientVariant::PredictedX0),
            _ => Err(format!(
                "unknown gradient variant {s:?} (expected \"xt\" or \"x0\")"
            )),
        }
    }
}

/// The contact-guidance constants of the paper.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactLossParams {
    /// τ_a: the ball's acceleration above which it is being touched, m/s². Default 2.
    #[serde(alias = "accel_threshold")]
    pub accel_threshold_mps2: f32,
    /// τ_d: the foot–ball distance under which the loss is zero, m. Default 0.1.
    #[serde(alias = "contact_distance")]
    pub contact_distance_m: f32,
    /// w_d: a grounded joint's distance counts this many times. Default 2.
    pub lifted_preference: f32,
}

impl Default for ContactLossParams {
    fn default() -> Self {
        ContactLossParams {
            accel_threshold_mps2: 2.0,
            contact_distance_m: 0.1,
            lifted_preference: 2.0,
        }
    }
}

/// How far the last denoising step, which adds no noise, moves against the
/// contact gradient (DSG's sphere has radius √n·σ only where noise is drawn).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LastStepRadius {
    /// 0, the official code's r = ‖sample − mean‖: the last step is the
    /// posterior mean, and guidance acts through the noisy guided steps. The
    /// default since the planned ball is decoded from b' and w_b together
    /// ([`smg_core::ball_decode`]): before, the page's fast dribble lost the
    /// ball with it (11 m after 3.6 s at 4.5 m/s), because the shipped model's
    /// w_b put the ball 2 m out and only the sphere's pull brought it back.
    #[default]
    Noise,
    /// √n_g·σ over the n_g numbers the loss depends on: as far as one noise
    /// draw would move them.
    GuidedDims,
    /// √n·σ, the noisy steps' sphere (about 20 normalised units at T = 8,
    /// all along the sparse contact gradient): with the ball decoded right it
    /// moves the plan so far that a fifth of the rollouts' ball turns have no
    /// foot at them (docs/results.md).
    Sphere,
}

impl std::str::FromStr for LastStepRadius {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "noise" => Ok(LastStepRadius::Noise),
            "guided-dims" => Ok(LastStepRadius::GuidedDims),
            "sphere" => Ok(LastStepRadius::Sphere),
            _ => Err(format!(
                "unknown last-step radius {s:?} (expected noise, guided-dims or sphere)"
            )),
        }
    }
}

/// Contact-guidance options of a planner.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GuidanceOptions {
    /// Which steps are guided. Default [`GuidanceSchedule::END2`] (the last two, the paper's).
    pub schedule: GuidanceSchedule,
    /// Which gradient drives the step. Default [`GradientVariant::PredictedX0`] (the official code's).
    pub variant: GradientVariant,
    /// DSG guidance rate w_r. Default 0.25: at 0.5 the guided steps bent the
    /// path (trajectory error 5.5° against 3.8° unguided on `smg eval`); at
    /// 0.25 guidance lowers foot sliding and missed contacts below the
    /// unguided run's for 0.1° of trajectory (docs/results.md).
    pub rate: f32,
    /// Loss constants. Default the paper's ([`ContactLossParams::default`]).
    pub loss: ContactLossParams,
    /// The last step's radius. Default [`LastStepRadius::Noise`].
    #[serde(default)]
    pub last_step: LastStepRadius,
}

impl Default for GuidanceOptions {
    fn default() -> Self {
        GuidanceOptions {
            schedule: GuidanceSchedule::END2,
            variant: GradientVariant::PredictedX0,
            rate: 0.25,
            loss: ContactLossParams::default(),
            last_step: LastStepRadius::Noise,
        }
    }
}
