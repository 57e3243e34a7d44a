//! The guided diffusion sampler (paper §3.3, Fig. 2): from noise x_T, each step
//! predicts x̂₀, forms the posterior mean c₁·x̂₀ + c₂·x_t and adds σ·z or, on the
//! guided steps, moves against the contact loss's gradient by DSG
//! ([`crate::guidance`]). [`denoise`] is the loop for both engines ([`Denoiser`]);
//! [`steps`] holds the respaced coefficients.

pub mod steps;

use crate::guidance::{GradientVariant, GuidanceOptions};
use crate::plan::PlanTimings;
use crate::planner::PlannerError;
use std::future::Future;
pub use steps::{SamplingError, SamplingSchedule};
use web_time::Instant;

/// The coefficients of one denoising step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// The training timestep the network is told.
    pub timestep: usize,
    /// Posterior mean coefficient of x̂₀.
    pub c1: f32,
    /// Posterior mean coefficient of x_t.
    pub c2: f32,
    /// Posterior standard deviation σ.
    pub sigma: f32,
    /// DSG guidance rate w_r (used on guided steps).
    pub rate: f32,
    /// The radius of a guided step that adds no noise (the last).
    pub last_step: crate::guidance::LastStepRadius,
}

/// One engine's motion model, as the sampler sees it; a motion is a plan's 45 × 168
/// normalised future frames in the engine's own storage.
pub trait Denoiser {
    /// A motion (x_t, x̂₀, a gradient or noise).
    type Motion;

    /// The sampler's noise: `k = 0` is x_T, `k ≥ 1` the z added by step k − 1.
    fn noise(&self, k: usize) -> Self::Motion;

    /// x̂₀ from x_t at training timestep `t` and, with a `variant`, the contact
    /// loss's gradient with respect to x̂₀ or x_t.
    fn predict(
        &self,
        x_t: &Self::Motion,
        t: usize,
        variant: Option<GradientVariant>,
    ) -> Result<(Self::Motion, Option<Self::Motion>), PlannerError>;

    /// One step from x_t given x̂₀: the posterior mean plus σ·z, or DSG against
    /// `gradient` when there is one; `z` is `None` on the last step.
    fn step(
        &self,
        x0: Self::Motion,
        x_t: &Self::Motion,
        gradient: Option<Self::Motion>,
        z: Option<Self::Motion>,
        step: &Step,
    ) -> Self::Motion;
}

/// What the sampler awaits between two denoising steps.
pub trait Pause {
    /// Lets other work run and says whether to go on with this replan.
    fn go_on(&mut self) -> impl Future<Output = bool>;
}

/// A pause that always goes on at once (native callers, benchmarks, tests).
#[derive(Clone, Copy, Debug, Default)]
pub struct NoPause;

impl Pause for NoPause {
    async fn go_on(&mut self) -> bool {
        true
    }
}

/// Denoises from x_T to x₀ over `schedule`, guiding the steps `guidance.schedule`
/// names and recording each step's time in `timings`; stops with
/// [`PlannerError::Interrupted`] when `pause` (awaited before each step) says so.
pub async fn denoise<D: Denoiser>(
    denoiser: &D,
    schedule: &SamplingSchedule,
    guidance: &GuidanceOptions,
    timings: &mut PlanTimings,
    pause: &mut impl Pause,
) -> Result<D::Motion, PlannerError> {
    let steps = schedule.len();
    let mut x = denoiser.noise(0);
    for k in 0..steps {
        if !pause.go_on().await {
            return Err(PlannerError::Interrupted);
        }
        let started = Instant::now();
        let step = Step {
            timestep: schedule.timesteps[k],
            c1: schedule.c1[k] as f32,
            c2: schedule.c2[k] as f32,
            sigma: schedule.sigma[k] as f32,
            rate: guidance.rate,
            last_step: guidance.last_step,
        };
        let z = (k + 1 < steps).then(|| denoiser.noise(k + 1));
        let guided = guidance.schedule.guided(k, steps);
        let variant = guided.then_some(guidance.variant);
        let (x0, gradient) = denoiser.predict(&x, step.timestep, variant)?;
        x = denoiser.step(x0, &x, gradient, z, &step);
        timings.mdm_steps_ms.push(crate::planner::ms(started));
        timings.guided.push(guided);
    }
    Ok(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guidance::GuidanceSchedule;
    use smg_model::Schedule;
    use std::cell::RefCell;

    /// A one-number "motion" whose model predicts x̂₀ = 0, recording what
    /// the sampler asks of it.
    #[derive(Default)]
    struct Recorder {
        calls: RefCell<Vec<(usize, bool, bool)>>,
    }

    impl Denoiser for Recorder {
        type Motion = f32;
        fn noise(&self, k: usize) -> f32 {
            k as f32
        }
        fn predict(
            &self,
            _: &f32,
            _: usize,
            v: Option<GradientVariant>,
        ) -> Result<(f32, Option<f32>), PlannerError> {
            Ok((0.0, v.map(|_| 1.0)))
        }
        fn step(&self, x0: f32, x_t: &f32, g: Option<f32>, z: Option<f32>, s: &Step) -> f32 {
            let call = (s.timestep, g.is_some(), z.is_some());
            self.calls.borrow_mut().push(call);
            x0 * s.c1 + x_t * s.c2 + z.unwrap_or(0.0) * s.sigma
        }
    }

    #[test]
    fn the_loop_visits_every_step_noisiest_first_and_guides_the_scheduled_ones() {
        let schedule = SamplingSchedule::respaced(&Schedule::cosine(8).unwrap(), 8).unwrap();
        let denoiser = Recorder::default();
        let mut timings = PlanTimings::default();
        let guidance = GuidanceOptions {
            schedule: GuidanceSchedule::END2,
            ..GuidanceOptions::default()
        };
        let mut pause = NoPause;
        let run = denoise(&denoiser, &schedule, &guidance, &mut timings, &mut pause);
        futures_lite::future::block_on(run).unwrap();
        let calls = denoiser.calls.borrow();
        let timesteps: Vec<usize> = calls.iter().map(|c| c.0).collect();
        assert_eq!(timesteps, vec![7, 6, 5, 4, 3, 2, 1, 0]);
        let guided: Vec<bool> = calls.iter().map(|c| c.1).collect();
        assert_eq!(
            guided,
            [false, false, false, false, false, false, true, true]
        );
        assert_eq!(timings.guided, guided);
        assert_eq!(timings.mdm_steps_ms.len(), 8);
        // Every step but the last adds noise.
        assert!(calls[..7].iter().all(|c| c.2) && !calls[7].2);
    }

    /// Says stop on its `n`-th pause.
    struct StopAfter(usize);

    impl Pause for StopAfter {
        async fn go_on(&mut self) -> bool {
            self.0 = self.0.saturating_sub(1);
            self.0 > 0
        }
    }

    #[test]
    fn a_pause_that_says_stop_ends_the_loop_before_the_next_step() {
        let schedule = SamplingSchedule::respaced(&Schedule::cosine(8).unwrap(), 4).unwrap();
        let denoiser = Recorder::default();
        let mut timings = PlanTimings::default();
        let guidance = GuidanceOptions::default();
        let mut pause = StopAfter(3);
        let run = denoise(&denoiser, &schedule, &guidance, &mut timings, &mut pause);
        let result = futures_lite::future::block_on(run);
        assert!(matches!(result, Err(PlannerError::Interrupted)));
        // Two pauses went on, the third stopped the loop before its step.
        assert_eq!(denoiser.calls.borrow().len(), 2);
        assert_eq!(timings.mdm_steps_ms.len(), 2);
    }
}
