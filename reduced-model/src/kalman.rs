//! Steady-state Kalman filter gain from the discrete algebraic Riccati equation (DARE).
//!
//! Model `x_{k+1} = A x_k + B u_k + w_k`, `y_k = C x_k + v_k`, `cov w = Q`, `cov v = R`. The predicted (a priori)
//! covariance `P` solves `P = A P A^T - A P C^T (C P C^T + R)^-1 C P A^T + Q`. The controller core runs the
//! current (filter) form `x_pred = A x + B u; x = x_pred + L (y - C x_pred)`, whose gain is
//! `L = P C^T (C P C^T + R)^-1` and whose estimation error evolves with `(I - L C) A`.
//!
//! The DARE is solved by the structure-preserving doubling algorithm (Chu, Fan, Lin 2005) applied to the dual
//! (control) form with `A^T, C^T`: quadratic convergence, so the slow modal poles (|z| within 1e-4 of 1 at 10 kHz)
//! converge in a few dozen iterations where plain Riccati recursion would need ~1e5.

use nalgebra::DMatrix;

/// Error of the Riccati solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KalmanError {
    #[error("doubling iteration did not converge after {0} steps (undetectable or unstabilisable model?)")]
    NoConvergence(usize),
    #[error("singular matrix in the doubling step or the innovation covariance")]
    Singular,
    #[error("dimension mismatch: {0}")]
    Dimensions(&'static str),
}

/// Steady-state filter design.
#[derive(Debug, Clone)]
pub struct KalmanDesign {
    /// Predicted covariance.
    pub p: DMatrix<f64>,
    /// Filter-form gain `N x p`.
    pub l: DMatrix<f64>,
    /// Estimation error matrix of the filter form, `(I - L C) A`.
    pub closed: DMatrix<f64>,
    /// Doubling iterations used.
    pub iterations: usize,
}

/// Solves the filter DARE and returns the filter-form gain.
pub fn steady_state_filter(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<KalmanDesign, KalmanError> {
    let n = a.nrows();
    if a.ncols() != n || c.ncols() != n || q.shape() != (n, n) || r.shape() != (c.nrows(), c.nrows()) {
        return Err(KalmanError::Dimensions("A n x n, C p x n, Q n x n, R p x p"));
    }
    let rinv = r.clone().try_inverse().ok_or(KalmanError::Singular)?;
    let id = DMatrix::<f64>::identity(n, n);
    // Dual control DARE X = F^T X F - F^T X G (..) + H with F = A^T: SDA iterates (A_k, G_k, H_k), H_k -> P.
    let mut ak = a.transpose();
    let mut gk = c.transpose() * &rinv * c;
    let mut hk = q.clone();
    const MAX_IT: usize = 200;
    for it in 1..=MAX_IT {
        let w = (&id + &gk * &hk).try_inverse().ok_or(KalmanError::Singular)?;
        let a_next = &ak * &w * &ak;
        let g_next = &gk + &ak * &w * &gk * ak.transpose();
        let h_next = &hk + ak.transpose() * &hk * &w * &ak;
        let delta = (&h_next - &hk).norm();
        let scale = h_next.norm();
        ak = a_next;
        gk = (&g_next + g_next.transpose()) * 0.5;
        hk = (&h_next + h_next.transpose()) * 0.5;
        if delta <= 1e-13 * scale {
            let p = hk;
            let s = c * &p * c.transpose() + r;
            let sinv = s.try_inverse().ok_or(KalmanError::Singular)?;
            let l = &p * c.transpose() * sinv;
            let closed = (&id - &l * c) * a;
            return Ok(KalmanDesign { p, l, closed, iterations: it });
        }
    }
    Err(KalmanError::NoConvergence(MAX_IT))
}

/// Residual of the filter DARE at `p`, relative to `|P|`.
pub fn dare_residual(a: &DMatrix<f64>, c: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>, p: &DMatrix<f64>) -> f64 {
    let s = c * p * c.transpose() + r;
    let k = a * p * c.transpose() * s.try_inverse().unwrap_or_else(|| DMatrix::zeros(r.nrows(), r.nrows()));
    let rhs = a * p * a.transpose() - &k * c * p * a.transpose() + q;
    (rhs - p).norm() / p.norm()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dense::spectral_radius;

    /// Scalar DARE: c^2 p^2 + (r (1 - a^2) - q c^2) p - q r = 0, positive root.
    #[test]
    fn scalar_closed_form() {
        for &(a, c, q, r) in &[(0.9, 1.0, 0.1, 1.0), (1.0, 2.0, 1e-6, 0.25), (1.2, 0.5, 3.0, 0.1)] {
            let m = |v: f64| DMatrix::from_element(1, 1, v);
            let d = steady_state_filter(&m(a), &m(c), &m(q), &m(r)).unwrap();
            let bq = r * (1.0 - a * a) - q * c * c;
            let p = (-bq + (bq * bq + 4.0 * c * c * q * r).sqrt()) / (2.0 * c * c);
            assert!((d.p[(0, 0)] - p).abs() < 1e-10 * p, "a={a}: {} vs {p}", d.p[(0, 0)]);
            let l = p * c / (c * c * p + r);
            assert!((d.l[(0, 0)] - l).abs() < 1e-10 * l);
            assert!(((1.0 - l * c) * a).abs() < 1.0);
        }
    }

    /// A lightly damped oscillator sampled fast plus a marginal rotation: the doubling result satisfies the DARE and
    /// the filter error dynamics are stable.
    #[test]
    fn oscillator_with_rotating_disturbance() {
        let (w, t) = (2.0 * std::f64::consts::PI * 20.0, 1e-4);
        let th = 100.0 * t;
        let mut ac = DMatrix::zeros(4, 4);
        ac[(0, 1)] = w;
        ac[(1, 0)] = -w;
        ac[(1, 1)] = -0.02 * w;
        ac[(1, 2)] = 1.0;
        let a = {
            let mut a = crate::zoh::zoh(&ac, &DMatrix::zeros(4, 1), t).0;
            a[(2, 2)] = th.cos();
            a[(2, 3)] = -th.sin();
            a[(3, 2)] = th.sin();
            a[(3, 3)] = th.cos();
            a
        };
        let c = DMatrix::from_row_slice(1, 4, &[1.0, 0.0, 0.0, 0.0]);
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![0.0, 1e-6, 1e-6, 1e-6]));
        let r = DMatrix::from_element(1, 1, 0.25);
        let d = steady_state_filter(&a, &c, &q, &r).unwrap();
        assert!(dare_residual(&a, &c, &q, &r, &d.p) < 1e-9);
        let rho = spectral_radius(&d.closed);
        assert!(rho < 1.0 && spectral_radius(&a) >= 1.0 - 1e-12, "rho {rho}");
    }
}
