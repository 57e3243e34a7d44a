//! SMGDiff's real-time controller (paper §3, Fig. 2; CAMDM's runtime):
//! user input → trajectory model + HFTE → guided diffusion → played frames.
//!
//! One library for the browser, the command line and the evaluation:
//! * [`input`]: arrows, hold-time speed, skills, smoothed target velocity;
//! * [`hfte`]: blending the predicted path with the target velocity;
//! * [`guidance`]: the contact loss, its gradient and the DSG step, on the device
//!   (burn autodiff) and on the host (a hand-written backward, what the packed CPU
//!   engine runs), and which steps are guided;
//! * [`sampler`]: the guided denoising loop (one, for both engines) and its step schedule;
//! * [`planner`]: one replan on any burn device, as an `async fn`;
//! * [`plan`]: planned frames and the safety check;
//! * [`inertialize`]: blending each new plan in;
//! * [`foot_lock`]: holding planted feet in place (two-bone IK);
//! * [`steer`]: turning a plan made before the arrows changed, until the next one;
//! * [`controller`]: playing frames at 30 Hz, the ball handoff, recentring;
//! * [`bvh`] and [`script`]: export and timed input for headless rollouts;
//! * [`start`]: the motion play starts from.

pub mod bvh;
pub mod controller;
pub mod foot_lock;
pub mod guidance;
pub mod hfte;
pub mod inertialize;
pub mod input;
pub mod plan;
pub mod planner;
pub mod sampler;
pub mod script;
pub mod start;
pub mod steer;

pub use controller::{Controller, ControllerOptions, Counters, PlayedFrame, ShotOptions};
pub use foot_lock::FootLockOptions;
pub use guidance::{GradientVariant, GuidanceOptions, GuidanceSchedule, LastStepRadius};
pub use input::{ControlInput, Direction8};
pub use plan::Plan;
pub use planner::{PlanRequest, Planner, PlannerError, PlannerOptions, SkillGuidance};
pub use start::StartMotion;
pub use steer::SteerOptions;
