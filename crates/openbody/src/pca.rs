//! The shape space: principal components of sampled T-posed bodies, scaled so that betas ~ N(0, 1).

use nalgebra::{DMatrix, SymmetricEigen};
use rayon::prelude::*;

use crate::error::OpenBodyError;

/// Principal components of `samples` (each a flattened body of the same length), centred on the
/// samples' mean.
pub struct ShapeSpace {
    pub mean: Vec<f64>,
    /// Unit-length component vectors, by decreasing variance.
    pub components: Vec<Vec<f64>>,
    /// Standard deviation of the samples along each component.
    pub std_devs: Vec<f64>,
    /// Fraction of the total variance each kept component explains.
    pub explained: Vec<f64>,
}

/// PCA through the (samples x samples) Gram matrix, which is small next to the 41,154-dimensional
/// bodies. Each Gram entry is one sequential dot product, so the result does not depend on threads.
/// Component signs are fixed so that each has a positive dot product with `reference` (the centred
/// template), i.e. a positive beta enlarges the body along that direction.
pub fn principal_components(
    samples: &[Vec<f64>],
    count: usize,
    reference: &[f64],
) -> Result<ShapeSpace, OpenBodyError> {
    let n = samples.len();
    let dim = reference.len();
    if n <= count || samples.iter().any(|s| s.len() != dim) {
        return Err(OpenBodyError::Numerical {
            what: "shape PCA".into(),
            detail: format!("needs more than {count} samples of length {dim}, got {n}"),
        });
    }
    let mut mean = vec![0.0; dim];
    for sample in samples {
        for (m, x) in mean.iter_mut().zip(sample) {
            *m += x;
        }
    }
    mean.iter_mut().for_each(|m| *m /= n as f64);
    let centred: Vec<Vec<f64>> = samples
        .par_iter()
        .map(|s| s.iter().zip(&mean).map(|(x, m)| x - m).collect())
        .collect();
    // Upper triangle only; the matrix is symmetric.
    let rows: Vec<Vec<f64>> = (0..n)
        .into_par_iter()
        .map(|i| (i..n).map(|j| dot(&centred[i], &centred[j])).collect())
        .collect();
    let gram = DMatrix::from_fn(n, n, |i, j| {
        if i <= j {
            rows[i][j - i]
        } else {
            rows[j][i - j]
        }
    });
    let eigen = SymmetricEigen::new(gram);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        eigen.eigenvalues[b]
            .total_cmp(&eigen.eigenvalues[a])
            .then(a.cmp(&b))
    });
    let total: f64 = eigen.eigenvalues.iter().filter(|&&l| l > 0.0).sum();
    let mut components = Vec::with_capacity(count);
    let mut std_devs = Vec::with_capacity(count);
    let mut explained = Vec::with_capacity(count);
    for &k in order.iter().take(count) {
        let lambda = eigen.eigenvalues[k];
        if lambda.is_nan() || lambda <= 0.0 {
            return Err(OpenBodyError::Numerical {
                what: "shape PCA".into(),
                detail: format!("component variance {lambda}"),
            });
        }
        let coefficients = eigen.eigenvectors.column(k);
        let mut component = vec![0.0; dim];
        for (c, sample) in coefficients.iter().zip(&centred) {
            for (x, s) in component.iter_mut().zip(sample) {
                *x += c * s;
            }
        }
        let norm = dot(&component, &component).sqrt();
        let sign = if dot(&component, reference) < 0.0 {
            -1.0
        } else {
            1.0
        };
        component.iter_mut().for_each(|x| *x *= sign / norm);
        components.push(component);
        std_devs.push((lambda / (n - 1) as f64).sqrt());
        explained.push(lambda / total);
    }
    Ok(ShapeSpace {
        mean,
        components,
        std_devs,
        explained,
    })
}

/// Dot product with four fixed accumulators (vectorisable, and the same order on every run).
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut lanes = [0.0; 4];
    let (a_chunks, b_chunks) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = a_chunks
        .remainder()
        .iter()
        .zip(b_chunks.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in a_chunks.zip(b_chunks) {
        for k in 0..4 {
            lanes[k] += x[k] * y[k];
        }
    }
    (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]) + tail
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_axis_and_spread_of_points_on_a_line() {
        // Points t * (3, 4) / 5 + noise-free offset: one component along (0.6, 0.8) with std of t.
        let ts = [-2.0, -1.0, 0.0, 1.0, 2.0];
        let samples: Vec<Vec<f64>> = ts
            .iter()
            .map(|t| vec![1.0 + 0.6 * t, 2.0 + 0.8 * t])
            .collect();
        let space = principal_components(&samples, 1, &[1.0, 1.0]).unwrap();
        assert!(
            (space.components[0][0] - 0.6).abs() < 1e-12
                && (space.components[0][1] - 0.8).abs() < 1e-12
        );
        let expected_std = (ts.iter().map(|t| t * t).sum::<f64>() / 4.0).sqrt();
        assert!((space.std_devs[0] - expected_std).abs() < 1e-12);
        assert!((space.explained[0] - 1.0).abs() < 1e-12);
        assert_eq!(space.mean, vec![1.0, 2.0]);
    }
}
