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
        let (mut c1, mut c2, mut variance) = (Vec::new(), Vec::new(), Vec::new());
        for (t, (&b, &a)) in betas.iter().zip(&alphas_cumprod).enumerate() {
            let prev = if t == 0 { 1.0 } else { alphas_cumprod[t - 1] };
            c1.push(b * prev.sqrt() / (1.0 - a));
            c2.push((1.0 - prev) * (1.0 - b).sqrt() / (1.0 - a));
            variance.push(b * (1.0 - prev) / (1.0 - a));
        }
        let log_variance_clipped: Vec<f64> = (0..steps)
            .map(|t| variance.get(t.max(1)).copied().unwrap_or(betas[0]).ln())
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
            let logvar = s.log_variance_clipped[t];
            assert!((logvar - lv[t]).abs() < 5e-5, "logvar[{t}] = {logvar}");
        }
    }

    #[test]
    fn schedules_of_every_supported_length_are_valid() {
        for steps in [2, 4, 8, 16, 32] {
            let s = Schedule::cosine(steps).unwrap();
            assert!(s.alphas_cumprod.windows(2).all(|w| w[1] < w[0]));
            assert!(s.betas.iter().all(|b| *b > 0.0 && *b <= 0.999));
            assert!(s.alphas_cumprod[steps - 1] < 0.05, "x_T is noise");
        }
        assert!(Schedule::cosine(0).is_err());
    }
}
