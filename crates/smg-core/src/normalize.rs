//! Normalisation statistics (mean and standard deviation per feature).

use serde::{Deserialize, Serialize};

/// Mean and standard deviation per feature. Features whose deviation is
/// below `min_std` (constant pads, for instance) are given `std = 1` so that
/// normalising never divides by zero and padding stays zero.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NormStats {
    /// Mean per feature.
    pub mean: Vec<f32>,
    /// Standard deviation per feature.
    pub std: Vec<f32>,
}

/// Errors of normalisation statistics.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum NormError {
    /// No samples were given.
    #[error("cannot compute normalisation statistics from zero samples")]
    Empty,
    /// A sample has the wrong number of features.
    #[error("sample {index} has {got} features, expected {expected}")]
    WrongWidth {
        /// Sample index.
        index: usize,
        /// Its width.
        got: usize,
        /// The expected width.
        expected: usize,
    },
    /// A non-finite value.
    #[error("sample {index} feature {feature} is not finite ({value})")]
    NotFinite {
        /// Sample index.
        index: usize,
        /// Feature index.
        feature: usize,
        /// The value.
        value: f32,
    },
}

impl NormStats {
    /// Deviation floor below which a feature is treated as constant.
    pub const MIN_STD: f32 = 1e-4;

    /// Computes the statistics of `samples`, each `dim` wide (accumulated in f64).
    pub fn compute<'a>(
        dim: usize,
        samples: impl IntoIterator<Item = &'a [f32]>,
    ) -> Result<Self, NormError> {
        let mut sum = vec![0.0f64; dim];
        let mut sq = vec![0.0f64; dim];
        let mut n = 0usize;
        for (index, s) in samples.into_iter().enumerate() {
            if s.len() != dim {
                return Err(NormError::WrongWidth {
                    index,
                    got: s.len(),
                    expected: dim,
                });
            }
            for (feature, &x) in s.iter().enumerate() {
                if !x.is_finite() {
                    return Err(NormError::NotFinite {
                        index,
                        feature,
                        value: x,
                    });
                }
                sum[feature] += x as f64;
                sq[feature] += (x as f64) * (x as f64);
            }
            n += 1;
        }
        if n == 0 {
            return Err(NormError::Empty);
        }
        let mean: Vec<f32> = sum.iter().map(|s| (s / n as f64) as f32).collect();
        let std = sum
            .iter()
            .zip(&sq)
            .map(|(s, q)| {
                let m = s / n as f64;
                let v = (q / n as f64 - m * m).max(0.0).sqrt() as f32;
                if v < Self::MIN_STD {
                    1.0
                } else {
                    v
                }
            })
            .collect();
        Ok(NormStats { mean, std })
    }

    /// Number of features.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// (x − mean) / std, in place.
    pub fn normalize(&self, x: &mut [f32]) {
        for (i, v) in x.iter_mut().enumerate() {
            let k = i % self.mean.len();
            *v = (*v - self.mean[k]) / self.std[k];
        }
    }

    /// x · std + mean, in place.
    pub fn denormalize(&self, x: &mut [f32]) {
        for (i, v) in x.iter_mut().enumerate() {
            let k = i % self.mean.len();
            *v = *v * self.std[k] + self.mean[k];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_and_round_trip() {
        let rows: Vec<Vec<f32>> = (0..100)
            .map(|i| vec![i as f32, 5.0, -(i as f32) * 2.0])
            .collect();
        let s = NormStats::compute(3, rows.iter().map(|r| r.as_slice())).unwrap();
        assert!((s.mean[0] - 49.5).abs() < 1e-4 && s.std[1] == 1.0);
        let mut x = vec![10.0, 5.0, -20.0, 60.0, 5.0, 3.0];
        let orig = x.clone();
        s.normalize(&mut x);
        assert_eq!(x[1], 0.0);
        s.denormalize(&mut x);
        for (a, b) in x.iter().zip(&orig) {
            assert!((a - b).abs() < 1e-4);
        }
    }

    #[test]
    fn rejects_bad_samples() {
        assert_eq!(
            NormStats::compute(2, std::iter::empty()),
            Err(NormError::Empty)
        );
        let bad = [1.0f32, f32::NAN];
        assert!(matches!(
            NormStats::compute(2, [&bad[..]]),
            Err(NormError::NotFinite { feature: 1, .. })
        ));
        assert!(matches!(
            NormStats::compute(3, [&bad[..]]),
            Err(NormError::WrongWidth { .. })
        ));
    }
}
