//! Real undamped modes of `(M, K)`: the basis of the pseudo-modal reduction.
//!
//! `K phi = omega^2 M phi` is solved as a standard symmetric problem through the Cholesky factor `M = L L^T`:
//! `(L^-1 K L^-T) psi = omega^2 psi`, `phi = L^-T psi`, which gives mass-normalised modes (`Phi^T M Phi = I`,
//! `Phi^T K Phi = diag(omega^2)`).
//!
//! The rotor's `M` and `K` do not couple the two bending planes (only the gyroscopic matrix does), and with nearly
//! equal bearing stiffnesses the x and y modes are almost degenerate. A single eigen-solve of the whole matrix would
//! return arbitrary mixtures of a near-degenerate pair; solving each plane separately returns pure planar modes, which
//! keeps the reduction deterministic and lets the state layout say "mode i, plane x".

use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// Error of the modal analysis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModesError {
    #[error("mass matrix is not symmetric positive definite")]
    MassNotPositiveDefinite,
    #[error("stiffness matrix has a non-positive eigenvalue {0:e} (free rigid-body motion?)")]
    StiffnessNotPositive(f64),
    #[error("matrices of different sizes: M is {m}x{m}, K is {k}x{k}")]
    SizeMismatch { m: usize, k: usize },
    #[error("M or K couples DOF {0} and DOF {1}, which were declared to be in different planes")]
    PlanesCoupled(usize, usize),
}

/// Mass-normalised real modes, sorted by ascending frequency.
#[derive(Debug, Clone)]
pub struct Modes {
    /// Natural frequencies, rad/s.
    pub omega_rad_s: Vec<f64>,
    /// Mode shapes as columns, `Phi^T M Phi = I`.
    pub phi: DMatrix<f64>,
    /// Plane index of each mode (index into the `planes` argument of [`planar_modes`], 0 for [`undamped_modes`]).
    pub plane: Vec<usize>,
}

/// All undamped modes of the symmetric pair `(m, k)`.
pub fn undamped_modes(m: &DMatrix<f64>, k: &DMatrix<f64>) -> Result<Modes, ModesError> {
    let n = m.nrows();
    if k.nrows() != n || m.ncols() != n || k.ncols() != n {
        return Err(ModesError::SizeMismatch { m: n, k: k.nrows() });
    }
    let l = m.clone().cholesky().ok_or(ModesError::MassNotPositiveDefinite)?.l();
    let linv_k = l.solve_lower_triangular(k).ok_or(ModesError::MassNotPositiveDefinite)?;
    let mut a = l.solve_lower_triangular(&linv_k.transpose()).ok_or(ModesError::MassNotPositiveDefinite)?;
    // Round-off makes `a` slightly unsymmetric; SymmetricEigen reads one triangle only, so symmetrise explicitly.
    a = (&a + a.transpose()) * 0.5;
    let eig = SymmetricEigen::new(a);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let mut omega = Vec::with_capacity(n);
    let mut psi = DMatrix::zeros(n, n);
    for (col, &i) in order.iter().enumerate() {
        let w2 = eig.eigenvalues[i];
        if w2 <= 0.0 {
            return Err(ModesError::StiffnessNotPositive(w2));
        }
        omega.push(w2.sqrt());
        psi.set_column(col, &eig.eigenvectors.column(i));
    }
    let mut phi = l.transpose().solve_upper_triangular(&psi).ok_or(ModesError::MassNotPositiveDefinite)?;
    for mut c in phi.column_iter_mut() {
        // Fix the arbitrary eigenvector sign: the largest entry is positive (deterministic export).
        let imax = c.iamax();
        if c[imax] < 0.0 {
            c.neg_mut();
        }
    }
    Ok(Modes { omega_rad_s: omega, phi, plane: vec![0; n] })
}

/// Undamped modes computed plane by plane: `planes[p]` lists the DOFs of plane `p` (together they must cover every
/// DOF exactly once, and `m`, `k` must not couple DOFs of different planes). The modes are embedded back into the
/// full DOF space and merged in ascending frequency.
pub fn planar_modes(m: &DMatrix<f64>, k: &DMatrix<f64>, planes: &[Vec<usize>]) -> Result<Modes, ModesError> {
    let n = m.nrows();
    if k.nrows() != n {
        return Err(ModesError::SizeMismatch { m: n, k: k.nrows() });
    }
    let mut plane_of = vec![usize::MAX; n];
    for (p, dofs) in planes.iter().enumerate() {
        for &d in dofs {
            plane_of[d] = p;
        }
    }
    for i in 0..n {
        for j in 0..n {
            if plane_of[i] != plane_of[j] && (m[(i, j)] != 0.0 || k[(i, j)] != 0.0) {
                return Err(ModesError::PlanesCoupled(i, j));
            }
        }
    }
    let mut all: Vec<(f64, usize, DVector<f64>)> = Vec::with_capacity(n);
    for (p, dofs) in planes.iter().enumerate() {
        let sub = |a: &DMatrix<f64>| DMatrix::from_fn(dofs.len(), dofs.len(), |i, j| a[(dofs[i], dofs[j])]);
        let modes = undamped_modes(&sub(m), &sub(k))?;
        for (c, &w) in modes.omega_rad_s.iter().enumerate() {
            let mut full = DVector::zeros(n);
            for (i, &d) in dofs.iter().enumerate() {
                full[d] = modes.phi[(i, c)];
            }
            all.push((w, p, full));
        }
    }
    // Stable sort: equal frequencies keep plane order, so the layout is deterministic.
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    let phi = DMatrix::from_columns(&all.iter().map(|t| t.2.clone()).collect::<Vec<_>>());
    Ok(Modes { omega_rad_s: all.iter().map(|t| t.0).collect(), phi, plane: all.iter().map(|t| t.1).collect() })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two equal masses on a chain ground-k-m-k-m: omega^2 = (3 -+ sqrt 5)/2 k/m.
    #[test]
    fn two_mass_chain_closed_form() {
        let (mass, k) = (2.0, 800.0);
        let m = DMatrix::from_row_slice(2, 2, &[mass, 0.0, 0.0, mass]);
        let kk = DMatrix::from_row_slice(2, 2, &[2.0 * k, -k, -k, k]);
        let modes = undamped_modes(&m, &kk).unwrap();
        let s5 = 5f64.sqrt();
        let expect = [((3.0 - s5) / 2.0 * k / mass).sqrt(), ((3.0 + s5) / 2.0 * k / mass).sqrt()];
        for (w, e) in modes.omega_rad_s.iter().zip(expect) {
            assert!((w - e).abs() < 1e-12 * e);
        }
        let pm = modes.phi.transpose() * &m * &modes.phi;
        let pk = modes.phi.transpose() * &kk * &modes.phi;
        assert!((pm - DMatrix::identity(2, 2)).norm() < 1e-12);
        assert!((pk[(0, 0)] - expect[0].powi(2)).abs() < 1e-9 && pk[(0, 1)].abs() < 1e-9);
        // First mode: both masses in phase, ratio golden.
        assert!((modes.phi[(1, 0)] / modes.phi[(0, 0)] - (1.0 + s5) / 2.0).abs() < 1e-12);
    }

    #[test]
    fn planes_are_solved_apart_and_merged() {
        // Jeffcott-like: plane x (DOF 0) stiffness 100, plane y (DOF 1) stiffness 100 (degenerate pair).
        let m = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 1.0]);
        let k = DMatrix::from_row_slice(2, 2, &[100.0, 0.0, 0.0, 100.0]);
        let modes = planar_modes(&m, &k, &[vec![0], vec![1]]).unwrap();
        assert_eq!(modes.plane, vec![0, 1]);
        assert_eq!(modes.phi, DMatrix::identity(2, 2));
        let coupled = DMatrix::from_row_slice(2, 2, &[100.0, 1.0, 1.0, 100.0]);
        assert_eq!(planar_modes(&m, &coupled, &[vec![0], vec![1]]).unwrap_err(), ModesError::PlanesCoupled(0, 1));
    }

    #[test]
    fn free_body_is_rejected() {
        let m = DMatrix::identity(2, 2);
        let k = DMatrix::from_row_slice(2, 2, &[1.0, -1.0, -1.0, 1.0]);
        assert!(matches!(undamped_modes(&m, &k), Err(ModesError::StiffnessNotPositive(_))));
    }
}
