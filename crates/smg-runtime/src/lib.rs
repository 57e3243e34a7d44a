//! SMGDiff's real-time controller (paper §3, Fig. 2; CAMDM's runtime):
//! user input → trajectory model + HFTE → guided diffusion → played frames.
//!
//! One library for the browser, the command line and the evaluation:
//! * [`input`]: arrows, hold-time speed, skills, smoothed target velocity;
//! * [`hfte`]: blending the predicted path with the target velocity;
//! * [`guidance`] and [`schedule`]: the contact loss, the DSG step and which steps are guided;
//! * [`contact_gradient`]: the same loss and DSG step on the host, with a hand-written
//!   backward (what the packed CPU engine, hence the page's CPU backend, runs);
//! * [`planner`]: one replan on any burn device, as an `async fn`;
//! * [`plan`]: planned frames and the safety check;
//! * [`inertialize`]: blending each new plan in;
//! * [`controller`]: playing frames at 30 Hz, the ball handoff, recentring;
//! * [`bvh`] and [`script`]: export and timed input for headless rollouts;
//! * [`start`]: the motion play starts from.

pub mod bvh;
pub mod contact_gradient;
pub mod controller;
pub mod guidance;
pub mod hfte;
pub mod inertialize;
pub mod input;
pub mod plan;
pub mod planner;
pub mod schedule;
pub mod script;
pub mod start;

pub use controller::{Controller, ControllerOptions, Counters, PlayedFrame};
pub use guidance::GradientVariant;
pub use input::{ControlInput, Direction8};
pub use plan::Plan;
pub use planner::{GuidanceOptions, PlanRequest, Planner, PlannerError, PlannerOptions};
pub use schedule::GuidanceSchedule;
pub use start::StartMotion;
