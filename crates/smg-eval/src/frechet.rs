//! Fréchet distance between Gaussians fitted to feature sets (the "FID" of
//! the paper, on skill-classifier features), divided by the feature dimension.

use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// Mean and covariance of a set of feature vectors.
#[derive(Clone, Debug)]
pub struct Gaussian {
    /// Mean.
    pub mean: DVector<f64>,
    /// Covariance (unbiased).
    pub cov: DMatrix<f64>,
    /// Samples it was fitted to.
    pub count: usize,
}

impl Gaussian {
    /// Fits a Gaussian to `features` (each of the same length); `None` for fewer than 2.
    pub fn fit(features: &[Vec<f32>]) -> Option<Self> {
        let n = features.len();
        let d = features.first()?.len();
        if n < 2 {
            return None;
        }
        let x = DMatrix::from_fn(n, d, |i, j| features[i][j] as f64);
        let mean = DVector::from_fn(d, |j, _| x.column(j).mean());
        let centred = DMatrix::from_fn(n, d, |i, j| x[(i, j)] - mean[j]);
        let cov = centred.transpose() * &centred / (n - 1) as f64;
        Some(Gaussian {
            mean,
            cov,
            count: n,
        })
    }
}

fn sqrt_psd(m: &DMatrix<f64>) -> DMatrix<f64> {
    let e = SymmetricEigen::new((m + m.transpose()) * 0.5);
    let d = DMatrix::from_diagonal(&e.eigenvalues.map(|v| v.max(0.0).sqrt()));
    &e.eigenvectors * d * e.eigenvectors.transpose()
}

/// ‖μ₁ − μ₂‖² + Tr(Σ₁ + Σ₂ − 2(Σ₁^{½} Σ₂ Σ₁^{½})^{½}), divided by the dimension.
pub fn frechet_distance(a: &Gaussian, b: &Gaussian) -> f64 {
    let d = a.mean.len();
    let diff = &a.mean - &b.mean;
    let s1 = sqrt_psd(&a.cov);
    let inner = &s1 * &b.cov * &s1;
    let e = SymmetricEigen::new((&inner + inner.transpose()) * 0.5);
    let tr_sqrt: f64 = e.eigenvalues.iter().map(|v| v.max(0.0).sqrt()).sum();
    let fd = diff.norm_squared() + a.cov.trace() + b.cov.trace() - 2.0 * tr_sqrt;
    fd.max(0.0) / d as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use smg_core::Rng;

    fn sample(n: usize, d: usize, shift: f32, scale: f32, seed: u64) -> Vec<Vec<f32>> {
        let mut r = Rng::new(seed);
        (0..n)
            .map(|_| (0..d).map(|_| r.normal() * scale + shift).collect())
            .collect()
    }

    #[test]
    fn identical_sets_are_at_distance_zero() {
        let a = Gaussian::fit(&sample(400, 8, 0.0, 1.0, 1)).unwrap();
        assert!(frechet_distance(&a, &a) < 1e-9);
    }

    #[test]
    fn known_gaussians_give_the_closed_form() {
        // N(0, I) vs N(m·1, s²I): d·m² + d·(1 + s² − 2s), divided by d.
        let (d, m, s) = (6, 0.5f32, 2.0f32);
        let a = Gaussian::fit(&sample(20000, d, 0.0, 1.0, 2)).unwrap();
        let b = Gaussian::fit(&sample(20000, d, m, s, 3)).unwrap();
        let want = (m * m + (1.0 + s * s - 2.0 * s)) as f64;
        let got = frechet_distance(&a, &b);
        assert!((got - want).abs() < 0.05, "{got} vs {want}");
    }
}
