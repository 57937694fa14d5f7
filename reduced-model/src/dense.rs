//! Dense eigenvalue helpers for the reduced model's own small matrices (at most a few dozen states). Everything
//! on the full FE rotor (banded solves, its eigenvalues) is the `rotor` crate's `LinearRotor`.

use nalgebra::DMatrix;

/// Largest `|lambda|` of a real square matrix (via the real Schur form).
pub fn spectral_radius(a: &DMatrix<f64>) -> f64 {
    a.clone().complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max)
}

/// Ascending positive imaginary parts of the eigenvalues of `a`, in Hz (oscillatory modes only).
pub fn damped_frequencies_hz(a: &DMatrix<f64>) -> Vec<f64> {
    let mut f: Vec<f64> = a
        .clone()
        .complex_eigenvalues()
        .iter()
        .filter(|z| z.im > 1e-9 * z.norm().max(1.0))
        .map(|z| z.im / (2.0 * std::f64::consts::PI))
        .collect();
    f.sort_by(|a, b| a.total_cmp(b));
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A damped oscillator `x'' + 2 zeta w x' + w^2 x = 0`: one frequency `w sqrt(1 - zeta^2)`, radius 1 for a
    /// rotation matrix.
    #[test]
    fn oscillator_frequency_and_rotation_radius() {
        let (w, zeta) = (50.0, 0.05);
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -w * w, -2.0 * zeta * w]);
        let f = damped_frequencies_hz(&a);
        let exact = w * (1.0 - zeta * zeta).sqrt() / (2.0 * std::f64::consts::PI);
        assert_eq!(f.len(), 1);
        assert!((f[0] - exact).abs() < 1e-12 * exact);
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        let r = DMatrix::from_row_slice(2, 2, &[c, -s, s, c]);
        assert!((spectral_radius(&r) - 1.0).abs() < 1e-14);
    }
}
