//! The denoising steps a replan takes ([`SamplingSchedule`]), in f64 from the
//! training schedule of `smg_model::Schedule`.

use smg_model::Schedule;

/// The denoising steps taken at inference: the training timesteps or an evenly
/// spaced subset ("respacing"), with the posterior coefficients between them.
#[derive(Clone, Debug, PartialEq)]
pub struct SamplingSchedule {
    /// Training timesteps visited, from noisiest to cleanest (fed to the network).
    pub timesteps: Vec<usize>,
    /// Posterior mean coefficient of x̂_0 for each visited step.
    pub c1: Vec<f64>,
    /// Posterior mean coefficient of x_t for each visited step.
    pub c2: Vec<f64>,
    /// Posterior standard deviation (clipped at the last step to the one before, as in training).
    pub sigma: Vec<f64>,
}

/// A sampling schedule that cannot be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SamplingError {
    /// More steps than the model was trained with.
    #[error("the model was trained with {trained} denoising steps; {asked} steps need a model trained with at least that many (retrain with \"steps\": {asked})")]
    TooManySteps {
        /// Steps asked for.
        asked: usize,
        /// Steps of the training schedule.
        trained: usize,
    },
    /// Zero steps.
    #[error("at least one denoising step is needed")]
    Zero,
}

impl SamplingSchedule {
    /// Visits `steps` of the `trained` schedule's timesteps, evenly spaced and
    /// always including the noisiest one; `steps == trained.steps` gives the
    /// training schedule exactly.
    pub fn respaced(trained: &Schedule, steps: usize) -> Result<Self, SamplingError> {
        let t_max = trained.steps;
        if steps == 0 {
            return Err(SamplingError::Zero);
        }
        if steps > t_max {
            return Err(SamplingError::TooManySteps {
                asked: steps,
                trained: t_max,
            });
        }
        let timesteps: Vec<usize> = (0..steps)
            .map(|k| {
                ((t_max - 1) as f64 - k as f64 * (t_max - 1) as f64 / (steps.max(2) - 1) as f64)
                    .round() as usize
            })
            .collect();
        let abar = |t: Option<usize>| t.map(|t| trained.alphas_cumprod[t]).unwrap_or(1.0);
        let (mut c1, mut c2, mut var) = (Vec::new(), Vec::new(), Vec::new());
        for (k, &t) in timesteps.iter().enumerate() {
            let (a_t, a_s) = (abar(Some(t)), abar(timesteps.get(k + 1).copied()));
            // The step to x_0 (a_s = 1) is exact; others are capped like the training betas.
            let beta = match k + 1 == timesteps.len() {
                true => 1.0 - a_t,
                false => (1.0 - a_t / a_s).min(0.999),
            };
            c1.push(beta * a_s.sqrt() / (1.0 - a_t));
            c2.push((1.0 - a_s) * (1.0 - beta).sqrt() / (1.0 - a_t));
            var.push(beta * (1.0 - a_s) / (1.0 - a_t));
        }
        let n = var.len();
        if n >= 2 {
            var[n - 1] = var[n - 2];
        } else {
            var[0] = trained.variance.get(1).copied().unwrap_or(trained.betas[0]);
        }
        Ok(SamplingSchedule {
            sigma: var.iter().map(|v| v.sqrt()).collect(),
            timesteps,
            c1,
            c2,
        })
    }

    /// Number of denoising steps.
    pub fn len(&self) -> usize {
        self.timesteps.len()
    }

    /// Whether there are no steps (never, for a built schedule).
    pub fn is_empty(&self) -> bool {
        self.timesteps.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn respacing_all_steps_is_the_training_schedule() {
        let s = Schedule::cosine(8).unwrap();
        let r = SamplingSchedule::respaced(&s, 8).unwrap();
        assert_eq!(r.timesteps, vec![7, 6, 5, 4, 3, 2, 1, 0]);
        for (k, &t) in r.timesteps.iter().enumerate() {
            assert!((r.c1[k] - s.c1[t]).abs() < 1e-12 && (r.c2[k] - s.c2[t]).abs() < 1e-12);
            let (got, want) = (r.sigma[k], s.sigma(t));
            assert!((got - want).abs() < 1e-9, "step {t}: {got} vs {want}");
        }
    }

    #[test]
    fn respaced_schedules_end_clean_and_refuse_extra_steps() {
        let s = Schedule::cosine(8).unwrap();
        for steps in [1, 2, 4] {
            let r = SamplingSchedule::respaced(&s, steps).unwrap();
            assert_eq!(r.len(), steps);
            assert_eq!(r.timesteps[0], 7);
            assert_eq!(*r.timesteps.last().unwrap(), if steps == 1 { 7 } else { 0 });
            // The last step maps straight to x̂_0.
            assert!((r.c1[steps - 1] - 1.0).abs() < 1e-9 && r.c2[steps - 1].abs() < 1e-9);
        }
        assert_eq!(
            SamplingSchedule::respaced(&s, 16),
            Err(SamplingError::TooManySteps {
                asked: 16,
                trained: 8
            })
        );
        assert_eq!(SamplingSchedule::respaced(&s, 0), Err(SamplingError::Zero));
    }
}
