//! Condensed prediction of one axis over the horizon (QP-STRUCTURE.md, "One axis at a time").
//!
//! Stacking eq. 2 over `N` steps gives positions and velocities as affine functions of the
//! input sequence `a = [a_0 .. a_{N-1}]`: `p = Phi_p z_0 + G_p a`, `v = Phi_v z_0 + G_v a`, row
//! `k` being the state after `k + 1` steps. Both `G` are lower-triangular Toeplitz, so they are
//! stored as matrices (for the constant QP rows) and evaluated with O(N) recurrences where a
//! trajectory is needed.

use crate::model::AxisState;
use crate::real::Real;
use nalgebra::SMatrix;

/// The constant prediction matrices of one axis.
#[derive(Clone, Debug)]
pub struct Prediction<T: Real, const N: usize> {
    /// Sampling time `Ts`, s.
    pub ts: T,
    /// `G_p[k][j] = Ts^2 ((k - j) + 1/2)` for `j <= k`.
    pub g_p: SMatrix<T, N, N>,
    /// `G_v[k][j] = Ts` for `j <= k`.
    pub g_v: SMatrix<T, N, N>,
}

impl<T: Real, const N: usize> Prediction<T, N> {
    /// Build the matrices for sampling time `ts`. Runs once, at construction.
    pub fn new(ts: T) -> Self {
        let mut g_p = SMatrix::<T, N, N>::zeros();
        let mut g_v = SMatrix::<T, N, N>::zeros();
        for k in 0..N {
            for j in 0..=k {
                g_p[(k, j)] = ts * ts * (T::from_int((k - j) as u32) + T::lit(0.5));
                g_v[(k, j)] = ts;
            }
        }
        Prediction { ts, g_p, g_v }
    }
}

/// Free response `Phi z_0` for sampling time `ts`: positions and velocities of steps 1..=N
/// with zero input. O(N), needs no matrix.
pub fn free_response<T: Real, const N: usize>(z0: AxisState<T>, ts: T) -> ([T; N], [T; N]) {
    let mut p = [T::zero(); N];
    let v = [z0.v; N];
    for k in 0..N {
        p[k] = z0.p + T::from_int(k as u32 + 1) * ts * z0.v;
    }
    (p, v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn condensed_matrices_match_rollout() {
        let pr = Prediction::<f64, 12>::new(0.25);
        let z0 = AxisState { p: 3.0, v: 21.0 };
        let mut a = [0.0; 12];
        for (k, ak) in a.iter_mut().enumerate() {
            *ak = libm::sin(k as f64) * 2.0;
        }
        // eq. 2 rolled out step by step, against the condensed form.
        let mut traj = [AxisState::default(); 12];
        let mut z = z0;
        for (t, ak) in traj.iter_mut().zip(&a) {
            z = z.step(*ak, pr.ts);
            *t = z;
        }
        let (fp, fv) = free_response::<f64, 12>(z0, pr.ts);
        let av = nalgebra::SVector::<f64, 12>::from_column_slice(&a);
        let p = pr.g_p * av;
        let v = pr.g_v * av;
        for k in 0..12 {
            assert!((fp[k] + p[k] - traj[k].p).abs() < 1e-12, "position row {k}");
            assert!((fv[k] + v[k] - traj[k].v).abs() < 1e-12, "velocity row {k}");
        }
    }
}
