//! Exact zero-order-hold discretisation.
//!
//! For `x' = A x + B u` with `u` held over `[kT, (k+1)T)`, `x_{k+1} = A_d x_k + B_d u_k` with
//! `A_d = e^{AT}`, `B_d = int_0^T e^{A s} ds B`. Both come out of one exponential of the augmented matrix
//! `exp([[A, B], [0, 0]] T) = [[A_d, B_d], [0, I]]` (Van Loan), which needs no inverse of `A` (the unbalance block is
//! a pure rotation and `A` may be singular).

use nalgebra::DMatrix;

/// `(A_d, B_d)` of `(a, b)` at period `t_s`.
pub fn zoh(a: &DMatrix<f64>, b: &DMatrix<f64>, t_s: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, m) = (a.nrows(), b.ncols());
    let mut aug = DMatrix::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(&(a * t_s));
    aug.view_mut((0, n), (n, m)).copy_from(&(b * t_s));
    let e = aug.exp();
    (e.view((0, 0), (n, n)).into_owned(), e.view((0, n), (n, m)).into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_first_order_closed_form() {
        let (a, b, t) = (-3.0, 2.0, 0.1);
        let (ad, bd) = zoh(&DMatrix::from_element(1, 1, a), &DMatrix::from_element(1, 1, b), t);
        assert!((ad[(0, 0)] - (a * t).exp()).abs() < 1e-15);
        assert!((bd[(0, 0)] - ((a * t).exp() - 1.0) / a * b).abs() < 1e-15);
    }

    /// Damped oscillator: A_d against the closed form, B_d against a Simpson quadrature of e^{As} B.
    #[test]
    fn damped_oscillator_against_closed_form_and_quadrature() {
        let (wn, zeta, t) = (2.0 * std::f64::consts::PI * 25.0, 0.05, 1e-4 * 37.0);
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -wn * wn, -2.0 * zeta * wn]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let (ad, bd) = zoh(&a, &b, t);
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        let s = zeta * wn;
        let e = (-s * t).exp();
        let (c, sn) = ((wd * t).cos(), (wd * t).sin());
        let exact = DMatrix::from_row_slice(
            2,
            2,
            &[e * (c + s / wd * sn), e * sn / wd, -e * wn * wn / wd * sn, e * (c - s / wd * sn)],
        );
        assert!((&ad - &exact).norm() < 1e-12, "{ad} vs {exact}");
        // e^{As} B is the second column of e^{As}; Simpson with 2000 panels.
        let col = |tau: f64| {
            let e = (-s * tau).exp();
            let (c, sn) = ((wd * tau).cos(), (wd * tau).sin());
            [e * sn / wd, e * (c - s / wd * sn)]
        };
        let n = 2000;
        let h = t / n as f64;
        let mut q = [0.0; 2];
        for i in 0..=n {
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            let v = col(i as f64 * h);
            q[0] += w * v[0] * h / 3.0;
            q[1] += w * v[1] * h / 3.0;
        }
        assert!((bd[(0, 0)] - q[0]).abs() < 1e-12 * q[0].abs().max(1e-12));
        assert!((bd[(1, 0)] - q[1]).abs() < 1e-10 * q[1].abs());
    }

    #[test]
    fn singular_rotation_block_is_fine() {
        // Pure rotation generator (singular-free but with zero trace) plus an integrator (singular).
        let w = 3.0;
        let a = DMatrix::from_row_slice(3, 3, &[0.0, -w, 0.0, w, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(3, 1, &[0.0, 0.0, 1.0]);
        let (ad, bd) = zoh(&a, &b, 0.5);
        assert!((ad[(0, 0)] - (1.5f64).cos()).abs() < 1e-14 && (ad[(1, 0)] - (1.5f64).sin()).abs() < 1e-14);
        assert!((bd[(2, 0)] - 0.5).abs() < 1e-15);
    }
}
