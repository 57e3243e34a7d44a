//! The cosine noise schedule and DDPM posterior coefficients (CAMDM's
//! "fixed small" variance), computed in f64.

/// Coefficients of a T-step cosine schedule, indexed by timestep t = 0..T.
#[derive(Clone, Debug, PartialEq)]
pub struct Schedule {
    /// Number of steps T.
    pub steps: usize,
    /// β_t.
    pub betas: Vec<f64>,
    /// ᾱ_t.
    pub alphas_cumprod: Vec<f64>,
    /// √ᾱ_t (for q(x_t | x_0)).
    pub sqrt_alphas_cumprod: Vec<f64>,
    /// √(1 − ᾱ_t).
    pub sqrt_one_minus_alphas_cumprod: Vec<f64>,
    /// Posterior mean coefficient of x̂_0.
    pub c1: Vec<f64>,
    /// Posterior mean coefficient of x_t.
    pub c2: Vec<f64>,
    /// Posterior variance.
    pub variance: Vec<f64>,
    /// log variance, clipped at t = 0 to the t = 1 value.
    pub log_variance_clipped: Vec<f64>,
}

/// Errors building a schedule.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("denoising steps must be between 1 and 1000, got {0}")]
pub struct StepsError(pub usize);

impl Schedule {
    /// The cosine schedule of Nichol & Dhariwal with T steps:
    /// ᾱ(t) = cos²(((t/T) + 0.008)/1.008 · π/2), β capped at 0.999.
    pub fn cosine(steps: usize) -> Result<Self, StepsError> {
        if steps == 0 || steps > 1000 {
            return Err(StepsError(steps));
        }
        let f = |t: f64| {
            (((t / steps as f64) + 0.008) / 1.008 * std::f64::consts::FRAC_PI_2)
                .cos()
                .powi(2)
        };
        let betas: Vec<f64> = (0..steps)
            .map(|i| (1.0 - f(i as f64 + 1.0) / f(i as f64)).min(0.999))
            .collect();
        let mut alphas_cumprod = Vec::with_capacity(steps);
        let mut acc = 1.0;
        for b in &betas {
            acc *= 1.0 - b;
            alphas_cumprod.push(acc);
        }
        let prev: Vec<f64> = (0..steps)
            .map(|t| if t == 0 { 1.0 } else { alphas_cumprod[t - 1] })
            .collect();
        let c1: Vec<f64> = (0..steps)
            .map(|t| betas[t] * prev[t].sqrt() / (1.0 - alphas_cumprod[t]))
            .collect();
        let c2: Vec<f64> = (0..steps)
            .map(|t| (1.0 - prev[t]) * (1.0 - betas[t]).sqrt() / (1.0 - alphas_cumprod[t]))
            .collect();
        let variance: Vec<f64> = (0..steps)
            .map(|t| betas[t] * (1.0 - prev[t]) / (1.0 - alphas_cumprod[t]))
            .collect();
        let log_variance_clipped: Vec<f64> = (0..steps)
            .map(|t| {
                if t == 0 {
                    variance.get(1).copied().unwrap_or(betas[0]).ln()
                } else {
                    variance[t].ln()
                }
            })
            .collect();
        Ok(Schedule {
            steps,
            sqrt_alphas_cumprod: alphas_cumprod.iter().map(|a| a.sqrt()).collect(),
            sqrt_one_minus_alphas_cumprod: alphas_cumprod
                .iter()
                .map(|a| (1.0 - a).sqrt())
                .collect(),
            betas,
            alphas_cumprod,
            c1,
            c2,
            variance,
            log_variance_clipped,
        })
    }

    /// Standard deviation of the posterior at step t (exp(½ · clipped log variance)).
    pub fn sigma(&self, t: usize) -> f64 {
        (0.5 * self.log_variance_clipped[t]).exp()
    }
}

/// The denoising steps actually taken at inference: the model's training
/// timesteps, or an evenly spaced subset of them ("respacing"), with the
/// posterior coefficients between consecutive kept timesteps.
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
    /// √ᾱ of the first visited timestep (to noise a start point).
    pub start_sqrt_alpha: f64,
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
        let mut timesteps: Vec<usize> = (0..steps)
            .map(|k| {
                ((t_max - 1) as f64 - k as f64 * (t_max - 1) as f64 / (steps.max(2) - 1) as f64)
                    .round() as usize
            })
            .collect();
        if steps == 1 {
            timesteps = vec![t_max - 1];
        }
        timesteps.dedup();
        let abar = |t: Option<usize>| t.map(|t| trained.alphas_cumprod[t]).unwrap_or(1.0);
        let (mut c1, mut c2, mut var) = (Vec::new(), Vec::new(), Vec::new());
        for (k, &t) in timesteps.iter().enumerate() {
            let (a_t, a_s) = (abar(Some(t)), abar(timesteps.get(k + 1).copied()));
            // The step to x_0 (a_s = 1) is exact; others are capped like the training betas.
            let beta = if k + 1 == timesteps.len() {
                1.0 - a_t
            } else {
                (1.0 - a_t / a_s).min(0.999)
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
            start_sqrt_alpha: trained.sqrt_alphas_cumprod[timesteps[0]],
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
    fn reproduces_camdm_four_step_golden_values() {
        let s = Schedule::cosine(4).unwrap();
        let c1 = [1.0, 0.75815, 0.58131, 0.37951];
        let c2 = [0.0, 0.23079, 0.31970, 0.02706];
        let lv = [-2.07126, -2.07126, -0.87062, -0.15666];
        for t in 0..4 {
            assert!((s.c1[t] - c1[t]).abs() < 5e-5, "c1[{t}] = {}", s.c1[t]);
            assert!((s.c2[t] - c2[t]).abs() < 5e-5, "c2[{t}] = {}", s.c2[t]);
            assert!(
                (s.log_variance_clipped[t] - lv[t]).abs() < 5e-5,
                "logvar[{t}] = {}",
                s.log_variance_clipped[t]
            );
        }
    }

    #[test]
    fn schedules_of_every_supported_length_are_valid() {
        for steps in [2, 4, 8, 16, 32] {
            let s = Schedule::cosine(steps).unwrap();
            assert!(s.alphas_cumprod.windows(2).all(|w| w[1] < w[0]));
            assert!(s.betas.iter().all(|b| *b > 0.0 && *b <= 0.999));
            assert!(
                s.alphas_cumprod[steps - 1] < 0.05,
                "x_T is nearly pure noise"
            );
        }
        assert!(Schedule::cosine(0).is_err());
    }

    #[test]
    fn respacing_all_steps_is_the_training_schedule() {
        let s = Schedule::cosine(8).unwrap();
        let r = SamplingSchedule::respaced(&s, 8).unwrap();
        assert_eq!(r.timesteps, vec![7, 6, 5, 4, 3, 2, 1, 0]);
        for (k, &t) in r.timesteps.iter().enumerate() {
            assert!((r.c1[k] - s.c1[t]).abs() < 1e-12 && (r.c2[k] - s.c2[t]).abs() < 1e-12);
            assert!(
                (r.sigma[k] - s.sigma(t)).abs() < 1e-9,
                "step {t}: {} vs {}",
                r.sigma[k],
                s.sigma(t)
            );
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
