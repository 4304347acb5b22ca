//! Workspace sampling of serial chains: tool positions and translational
//! manipulability over a joint grid.

use super::SerialChain;
use crate::error::{Error, Result};
use phalanx_math::{check, manipulability};

/// Largest grid [`SerialChain::sample_workspace`] builds: ten million
/// samples, about 1 GiB with their joint vectors.
pub const MAX_WORKSPACE_SAMPLES: usize = 10_000_000;
use phalanx_math::na::{Matrix6xX, Vector3};

/// One sample of [`SerialChain::sample_workspace`].
#[derive(Debug, Clone, PartialEq)]
pub struct ChainSample {
    /// Joint values, rad or m.
    pub q: Vec<f64>,
    /// Tool position, metres.
    pub position: Vector3<f64>,
    /// Yoshikawa manipulability of the 3 × dof positional Jacobian,
    /// `sqrt(det(J Jᵀ))` (zero for chains of fewer than three joints).
    pub manipulability: f64,
}

impl SerialChain {
    /// Tool positions and manipulability on a grid of `steps` values per
    /// independent joint across its electrical limits (`[−π, π]` for an
    /// unlimited joint). With the `rayon` feature the grid is split over
    /// threads by the first joint's values.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for fewer than two steps or a chain
    /// without joints, [`Error::TooLarge`] for a grid of more than
    /// [`MAX_WORKSPACE_SAMPLES`].
    pub fn sample_workspace(&self, steps: usize) -> Result<Vec<ChainSample>> {
        let n = self.dof();
        if steps < 2 || n == 0 {
            return Err(Error::InvalidParameter {
                name: "steps",
                value: steps as f64,
                reason: "needs at least 2 per joint, and at least one joint",
            });
        }
        let total = check::size("workspace samples", &vec![steps; n], MAX_WORKSPACE_SAMPLES)?;
        let axes: Vec<Vec<f64>> = self
            .variable_limits()
            .into_iter()
            .map(|(lo, hi)| {
                let (lo, hi) = (lo.max(-std::f64::consts::PI), hi.min(std::f64::consts::PI));
                (0..steps)
                    .map(|i| lo + (hi - lo) * i as f64 / (steps - 1) as f64)
                    .collect()
            })
            .collect();
        let per_first = total / steps;
        let run = |first: usize| -> Result<Vec<ChainSample>> {
            let mut out = Vec::with_capacity(per_first);
            let mut j = Matrix6xX::zeros(n);
            let mut q = vec![0.0; n];
            for index in 0..per_first {
                // Mixed-radix digits of `index` pick the other joints' values.
                let mut rest = index;
                q[0] = axes[0][first];
                for k in (1..n).rev() {
                    q[k] = axes[k][rest % steps];
                    rest /= steps;
                }
                let tip = self.jacobian_into(&q, &mut j)?;
                out.push(ChainSample {
                    q: q.clone(),
                    position: tip.translation.vector,
                    manipulability: manipulability(&j.fixed_rows::<3>(0))?,
                });
            }
            Ok(out)
        };
        #[cfg(feature = "rayon")]
        let parts: Result<Vec<Vec<ChainSample>>> = {
            use rayon::prelude::*;
            (0..steps).into_par_iter().map(run).collect()
        };
        #[cfg(not(feature = "rayon"))]
        let parts: Result<Vec<Vec<ChainSample>>> = (0..steps).map(run).collect();
        Ok(parts?.into_iter().flatten().collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::extra_fingers;
    use approx::assert_relative_eq;

    #[test]
    fn grid_covers_the_limits() {
        let finger = extra_fingers::robotic_thumb();
        let samples = finger.sample_workspace(5).unwrap();
        assert_eq!(samples.len(), 125);
        // Every sample's position is the FK of its joints.
        for s in samples.iter().step_by(17) {
            assert_relative_eq!(
                s.position,
                finger.fk(&s.q).unwrap().translation.vector,
                epsilon = 1e-15
            );
        }
        // The grid includes the corners of the limits.
        assert!(samples.iter().any(|s| {
            s.q.iter()
                .all(|&v| (v + std::f64::consts::FRAC_PI_2).abs() < 1e-12)
        }));
        // Straight out (all zeros, the middle of the grid) is singular.
        let straight = samples
            .iter()
            .find(|s| s.q.iter().all(|v| v.abs() < 1e-12))
            .unwrap();
        assert!(straight.manipulability < 1e-12);
        assert!(samples.iter().any(|s| s.manipulability > 1e-4));
        assert!(matches!(
            finger.sample_workspace(1),
            Err(Error::InvalidParameter { .. })
        ));
    }
}
