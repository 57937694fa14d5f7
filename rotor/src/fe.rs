//! Finite-element assembly of the lateral rotor model (Euler-Bernoulli or Timoshenko shaft, rigid discs, linear
//! bearings).
//!
//! Elements are assembled into a rotor the way ROSS does it: a list of shaft elements, discs and bearings, each
//! giving its own small matrices, scattered into banded global matrices ([`BandMatrix`], 7 sub/super-diagonals).
//!
//! Per node the DOFs are `[u_x, u_y, theta_x, theta_y]`. Spin is about +z (x -> y), `theta_y = +du_x/dz` and
//! `theta_x = -du_y/dz` (Friswell / ROSS convention). The xz plane therefore uses the textbook planar beam in
//! `(u_x, theta_y)`, and the yz plane the same beam in `(u_y, -theta_x)`: one planar derivation serves both planes
//! through that sign map. The equation of motion is
//! `M q'' + (C + Omega G) q' + K q = f`, with `G` skew-symmetric. The gyroscopic terms follow from the angular
//! momentum of a slice `H ~ Ip Omega (theta_y, -theta_x, 1) + Id (theta_x', theta_y', 0)`, which gives
//! `Id theta_x'' + Omega Ip theta_y' = M_x` and `Id theta_y'' - Omega Ip theta_x' = M_y`; a forward whirl is
//! stiffened.

use crate::band::{BandError, BandMatrix};
use crate::spec::{RotorSpec, SpecError};
use nalgebra::DMatrix;

/// DOFs per node.
pub const DOF_PER_NODE: usize = 4;
/// Half bandwidth of every assembled matrix: an element couples the 8 DOFs of two neighbouring nodes.
pub const HALF_BAND: usize = 2 * DOF_PER_NODE - 1;

/// Lateral DOF of a node.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Dof {
    Ux = 0,
    Uy = 1,
    Tx = 2,
    Ty = 3,
}

/// Global DOF index (0-based) of a 1-based node: `4 (node - 1) + {0, 1, 2, 3}`.
///
/// `node` must be >= 1 (node numbers are 1-based everywhere in the spec and the CLI).
#[inline]
pub const fn dof(node_1based: usize, d: Dof) -> usize {
    DOF_PER_NODE * (node_1based - 1) + d as usize
}

/// Local positions of the xz-plane planar DOFs `(w1, w1', w2, w2') = (u_x1, theta_y1, u_x2, theta_y2)`.
const XZ: [usize; 4] = [0, 3, 4, 7];
/// Local positions of the yz-plane planar DOFs `(v1, v1', v2, v2') = (u_y1, -theta_x1, u_y2, -theta_x2)`.
const YZ: [usize; 4] = [1, 2, 5, 6];
const YZ_SIGN: [f64; 4] = [1.0, -1.0, 1.0, -1.0];

/// Shear deformation of a Timoshenko element: the shear modulus and the section's shear coefficient `kappa`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shear {
    pub shear_modulus_pa: f64,
    pub coefficient: f64,
}

impl Shear {
    /// Cowper's shear coefficient of a solid circular section, `6 (1 + nu) / (7 + 6 nu)` (0.886 for steel).
    pub fn solid_circle(shear_modulus_pa: f64, poisson_ratio: f64) -> Shear {
        Shear { shear_modulus_pa, coefficient: 6.0 * (1.0 + poisson_ratio) / (7.0 + 6.0 * poisson_ratio) }
    }
}

/// Solid circular shaft element between two consecutive nodes: Euler-Bernoulli, or Timoshenko when `shear` is
/// given (Nelson's element as Friswell et al. write it, with `Phi = 12 E I / (kappa G A L^2)`; `Phi = 0` is the
/// Euler-Bernoulli element exactly).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamElement {
    /// Left node, 1-based; the right node is `node + 1`.
    pub node: usize,
    pub length_m: f64,
    pub diameter_m: f64,
    pub density_kg_m3: f64,
    pub youngs_modulus_pa: f64,
    /// Include the consistent rotary-inertia matrix.
    pub rotary_inertia: bool,
    /// Include the gyroscopic matrix.
    pub gyroscopic: bool,
    /// Shear deformation (Timoshenko); `None`: Euler-Bernoulli.
    pub shear: Option<Shear>,
}

type Mat8 = [[f64; 8]; 8];
type Mat4 = [[f64; 4]; 4];

impl BeamElement {
    pub fn area_m2(&self) -> f64 {
        std::f64::consts::PI * self.diameter_m.powi(2) / 4.0
    }
    /// Diametral second moment of area `pi d^4 / 64`.
    pub fn second_moment_m4(&self) -> f64 {
        std::f64::consts::PI * self.diameter_m.powi(4) / 64.0
    }
    pub fn mass_kg(&self) -> f64 {
        self.density_kg_m3 * self.area_m2() * self.length_m
    }

    /// Shear-deformation parameter `Phi = 12 E I / (kappa G A L^2)` (0 without shear).
    pub fn shear_parameter(&self) -> f64 {
        self.shear.map_or(0.0, |s| {
            12.0 * self.youngs_modulus_pa * self.second_moment_m4()
                / (s.coefficient * s.shear_modulus_pa * self.area_m2() * self.length_m.powi(2))
        })
    }

    /// Rotary-inertia (and gyroscopic) shape: `int_0^L N_theta^T N_theta dz` of the section rotations, which for
    /// `Phi = 0` is the slope Gram matrix of the cubic Hermite functions `1/(30 L) [36, 3L, ...]`.
    fn slope_gram(&self) -> Mat4 {
        let (l, p) = (self.length_m, self.shear_parameter());
        if p == 0.0 {
            // the Euler-Bernoulli matrix as it was always written, so its bits do not move
            let c = 1.0 / (30.0 * l);
            return [
                [36.0 * c, 3.0 * l * c, -36.0 * c, 3.0 * l * c],
                [3.0 * l * c, 4.0 * l * l * c, -3.0 * l * c, -l * l * c],
                [-36.0 * c, -3.0 * l * c, 36.0 * c, -3.0 * l * c],
                [3.0 * l * c, -l * l * c, -3.0 * l * c, 4.0 * l * l * c],
            ];
        }
        let c = 1.0 / (30.0 * (1.0 + p).powi(2) * l);
        let (m7, m8, m9, m10) = (36.0, 3.0 - 15.0 * p, 4.0 + 5.0 * p + 10.0 * p * p, 1.0 + 5.0 * p - 5.0 * p * p);
        [
            [m7 * c, m8 * l * c, -m7 * c, m8 * l * c],
            [m8 * l * c, m9 * l * l * c, -m8 * l * c, -m10 * l * l * c],
            [-m7 * c, -m8 * l * c, m7 * c, -m8 * l * c],
            [m8 * l * c, -m10 * l * l * c, -m8 * l * c, m9 * l * l * c],
        ]
    }

    /// Planar bending stiffness `EI / ((1 + Phi) L^3) [...]`.
    fn planar_stiffness(&self) -> Mat4 {
        let (l, p) = (self.length_m, self.shear_parameter());
        if p == 0.0 {
            let c = self.youngs_modulus_pa * self.second_moment_m4() / l.powi(3);
            return [
                [12.0 * c, 6.0 * l * c, -12.0 * c, 6.0 * l * c],
                [6.0 * l * c, 4.0 * l * l * c, -6.0 * l * c, 2.0 * l * l * c],
                [-12.0 * c, -6.0 * l * c, 12.0 * c, -6.0 * l * c],
                [6.0 * l * c, 2.0 * l * l * c, -6.0 * l * c, 4.0 * l * l * c],
            ];
        }
        let c = self.youngs_modulus_pa * self.second_moment_m4() / ((1.0 + p) * l.powi(3));
        let (d, o) = ((4.0 + p) * l * l * c, (2.0 - p) * l * l * c);
        [
            [12.0 * c, 6.0 * l * c, -12.0 * c, 6.0 * l * c],
            [6.0 * l * c, d, -6.0 * l * c, o],
            [-12.0 * c, -6.0 * l * c, 12.0 * c, -6.0 * l * c],
            [6.0 * l * c, o, -6.0 * l * c, d],
        ]
    }

    /// Planar consistent translational mass `rho A L / (840 (1 + Phi)^2) [...]` (`rho A L / 420 [156, ...]` at
    /// `Phi = 0`).
    fn planar_translational_mass(&self) -> Mat4 {
        let (l, p) = (self.length_m, self.shear_parameter());
        if p == 0.0 {
            let c = self.density_kg_m3 * self.area_m2() * l / 420.0;
            return [
                [156.0 * c, 22.0 * l * c, 54.0 * c, -13.0 * l * c],
                [22.0 * l * c, 4.0 * l * l * c, 13.0 * l * c, -3.0 * l * l * c],
                [54.0 * c, 13.0 * l * c, 156.0 * c, -22.0 * l * c],
                [-13.0 * l * c, -3.0 * l * l * c, -22.0 * l * c, 4.0 * l * l * c],
            ];
        }
        let c = self.density_kg_m3 * self.area_m2() * l / (840.0 * (1.0 + p).powi(2));
        let p2 = p * p;
        let m1 = 312.0 + 588.0 * p + 280.0 * p2;
        let m2 = 44.0 + 77.0 * p + 35.0 * p2;
        let m3 = 108.0 + 252.0 * p + 140.0 * p2;
        let m4 = 26.0 + 63.0 * p + 35.0 * p2;
        let m5 = 8.0 + 14.0 * p + 7.0 * p2;
        let m6 = 6.0 + 14.0 * p + 7.0 * p2;
        [
            [m1 * c, m2 * l * c, m3 * c, -m4 * l * c],
            [m2 * l * c, m5 * l * l * c, m4 * l * c, -m6 * l * l * c],
            [m3 * c, m4 * l * c, m1 * c, -m2 * l * c],
            [-m4 * l * c, -m6 * l * l * c, -m2 * l * c, m5 * l * l * c],
        ]
    }

    /// Planar consistent mass: translational plus, when asked for, rotary `rho I int N_theta^T N_theta`.
    fn planar_mass(&self) -> Mat4 {
        let mut m = self.planar_translational_mass();
        if self.rotary_inertia {
            let s = self.slope_gram();
            let ri = self.density_kg_m3 * self.second_moment_m4();
            for (mr, sr) in m.iter_mut().zip(&s) {
                for (a, b) in mr.iter_mut().zip(sr) {
                    *a += ri * b;
                }
            }
        }
        m
    }

    /// The same planar symmetric matrix in both planes, through the `(u_y, -theta_x)` sign map.
    fn both_planes(p: &Mat4) -> Mat8 {
        let mut out = [[0.0; 8]; 8];
        for i in 0..4 {
            for j in 0..4 {
                out[XZ[i]][XZ[j]] = p[i][j];
                out[YZ[i]][YZ[j]] = YZ_SIGN[i] * YZ_SIGN[j] * p[i][j];
            }
        }
        out
    }

    /// 8x8 stiffness in local order `[u_x1, u_y1, theta_x1, theta_y1, u_x2, ...]`.
    pub fn stiffness(&self) -> Mat8 {
        Self::both_planes(&self.planar_stiffness())
    }

    /// 8x8 consistent mass (translational + optional rotary inertia).
    pub fn mass(&self) -> Mat8 {
        Self::both_planes(&self.planar_mass())
    }

    /// 8x8 gyroscopic matrix (per unit spin rad/s), skew-symmetric: `rho J int N'^T N'` between the planes with
    /// `J = 2 I` the polar second moment.
    pub fn gyroscopic_matrix(&self) -> Mat8 {
        let mut out = [[0.0; 8]; 8];
        if !self.gyroscopic {
            return out;
        }
        let s = self.slope_gram();
        let rj = self.density_kg_m3 * 2.0 * self.second_moment_m4();
        for i in 0..4 {
            for j in 0..4 {
                // theta_y-type rows (xz) couple to -theta_x-type columns (yz) with +rho J S, and back with -rho J S
                out[XZ[i]][YZ[j]] = YZ_SIGN[j] * rj * s[i][j];
                out[YZ[i]][XZ[j]] = -YZ_SIGN[i] * rj * s[i][j];
            }
        }
        out
    }
}

/// Rigid disc at a node: mass, diametral and polar inertia.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscElement {
    pub node: usize,
    pub mass_kg: f64,
    pub diametral_inertia_kg_m2: f64,
    pub polar_inertia_kg_m2: f64,
}

impl DiscElement {
    pub fn mass(&self) -> Mat4 {
        let (m, id) = (self.mass_kg, self.diametral_inertia_kg_m2);
        [[m, 0.0, 0.0, 0.0], [0.0, m, 0.0, 0.0], [0.0, 0.0, id, 0.0], [0.0, 0.0, 0.0, id]]
    }
    /// `G[theta_x, theta_y] = Ip`, `G[theta_y, theta_x] = -Ip`.
    pub fn gyroscopic_matrix(&self) -> Mat4 {
        let ip = self.polar_inertia_kg_m2;
        let mut g = [[0.0; 4]; 4];
        g[2][3] = ip;
        g[3][2] = -ip;
        g
    }
}

/// Linear bearing (spring and dashpot to ground) on the translations of a node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BearingElement {
    pub node: usize,
    pub kx_n_m: f64,
    pub ky_n_m: f64,
    pub cx_ns_m: f64,
    pub cy_ns_m: f64,
}

/// Add the damper's linear (small-motion) damping `c_ns_m` in x and y at `node` to a damping matrix: the one place
/// the linearised MRSFD enters a `C` (linear analyses, the plant's linear start, the design step).
pub fn add_damper_damping(c: &mut BandMatrix, node: usize, c_ns_m: f64) -> Result<(), BandError> {
    if c_ns_m != 0.0 {
        for d in [Dof::Ux, Dof::Uy] {
            let i = dof(node, d);
            c.add(i, i, c_ns_m)?;
        }
    }
    Ok(())
}

/// Dense copies of the four global matrices, for the reduced-model generator and the dense eigen-analyses.
#[derive(Debug, Clone, PartialEq)]
pub struct DenseMatrices {
    pub m: DMatrix<f64>,
    pub k: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub g: DMatrix<f64>,
}

/// The assembled linear rotor: `M q'' + (C + Omega G) q' + K q = f(t, q, q')`.
///
/// `m` holds shaft and disc inertia, `k` the shaft plus the linear bearings, `c` the bearing damping, `g` the
/// gyroscopic matrix per unit spin (rad/s). The nonlinear forces (cubic foundation, unbalance, MRSFD) are not in
/// these matrices.
#[derive(Debug, Clone, PartialEq)]
pub struct FeModel {
    pub n_nodes: usize,
    pub ndof: usize,
    pub m: BandMatrix,
    pub k: BandMatrix,
    pub c: BandMatrix,
    pub g: BandMatrix,
    /// Axial position of each node (index = node - 1), first node at z = 0.
    pub node_z_m: Vec<f64>,
    pub elements: Vec<BeamElement>,
    pub discs: Vec<DiscElement>,
    pub bearings: Vec<BearingElement>,
}

fn band_err(e: BandError) -> SpecError {
    SpecError::invalid("fe assembly", e, "elements that fit the model's node range")
}

impl FeModel {
    /// Assemble the rotor of a validated spec (the spec is validated again here, so any spec may be passed).
    pub fn assemble(spec: &RotorSpec) -> Result<FeModel, SpecError> {
        spec.validate()?;
        let le = spec.element_length_m();
        let mut elements = Vec::with_capacity(spec.shaft.n_elements);
        for e in 1..=spec.shaft.n_elements {
            let d = spec.element_diameter_m(e).ok_or_else(|| {
                SpecError::invalid(
                    "shaft.segments",
                    format!("(element {e} uncovered)"),
                    "segments covering every element",
                )
            })?;
            elements.push(BeamElement {
                node: e,
                length_m: le,
                diameter_m: d,
                density_kg_m3: spec.material.density_kg_m3,
                youngs_modulus_pa: spec.material.youngs_modulus_pa,
                rotary_inertia: spec.shaft.rotary_inertia,
                gyroscopic: spec.shaft.gyroscopic,
                shear: shaft_shear(spec),
            });
        }
        let mut discs = Vec::new();
        for d in spec.all_discs() {
            let (mass_kg, id, ip) = spec
                .disc_properties_of(d)
                .ok_or_else(|| SpecError::invalid("disc.node", d.node, "a node with a shaft diameter"))?;
            discs.push(DiscElement {
                node: d.node,
                mass_kg,
                diametral_inertia_kg_m2: id,
                polar_inertia_kg_m2: if spec.shaft.gyroscopic { ip } else { 0.0 },
            });
        }
        let bearings: Vec<BearingElement> = spec
            .bearings
            .each()
            .iter()
            .map(|b| BearingElement {
                node: b.node,
                kx_n_m: b.kx_n_m,
                ky_n_m: b.ky_n_m,
                cx_ns_m: b.cx_ns_m,
                cy_ns_m: b.cy_ns_m,
            })
            .collect();
        Self::from_elements(elements, discs, bearings)
    }

    /// Assemble from element lists (nodes 1-based; shaft element `i` joins nodes `i` and `i + 1`). The number of
    /// nodes is one more than the largest node any shaft element reaches.
    pub fn from_elements(
        elements: Vec<BeamElement>,
        discs: Vec<DiscElement>,
        bearings: Vec<BearingElement>,
    ) -> Result<FeModel, SpecError> {
        let n_nodes = elements.iter().map(|e| e.node + 1).max().unwrap_or(0);
        if n_nodes < 2 {
            return Err(SpecError::invalid("shaft.n_elements", elements.len(), "at least one shaft element"));
        }
        for e in &elements {
            if e.node == 0 {
                return Err(SpecError::invalid("shaft element node", 0, "a 1-based node"));
            }
        }
        let in_range = |field: &str, node: usize| {
            if (1..=n_nodes).contains(&node) {
                Ok(())
            } else {
                Err(SpecError::invalid(field, node, format!("a node in 1..={n_nodes}")))
            }
        };
        for d in &discs {
            in_range("disc.node", d.node)?;
        }
        for b in &bearings {
            in_range("bearings.nodes", b.node)?;
        }
        let ndof = DOF_PER_NODE * n_nodes;
        let mut m = BandMatrix::zeros(ndof, HALF_BAND, HALF_BAND);
        let mut k = m.clone();
        let mut c = m.clone();
        let mut g = m.clone();
        let mut node_z_m = vec![0.0; n_nodes];
        let mut sorted: Vec<&BeamElement> = elements.iter().collect();
        sorted.sort_by_key(|e| e.node);
        for e in &sorted {
            node_z_m[e.node] = node_z_m[e.node - 1] + e.length_m;
        }
        for e in &elements {
            let r0 = dof(e.node, Dof::Ux);
            m.add_block(r0, r0, &e.mass()).map_err(band_err)?;
            k.add_block(r0, r0, &e.stiffness()).map_err(band_err)?;
            g.add_block(r0, r0, &e.gyroscopic_matrix()).map_err(band_err)?;
        }
        for d in &discs {
            let r0 = dof(d.node, Dof::Ux);
            m.add_block(r0, r0, &d.mass()).map_err(band_err)?;
            g.add_block(r0, r0, &d.gyroscopic_matrix()).map_err(band_err)?;
        }
        for b in &bearings {
            let (ix, iy) = (dof(b.node, Dof::Ux), dof(b.node, Dof::Uy));
            k.add(ix, ix, b.kx_n_m).map_err(band_err)?;
            k.add(iy, iy, b.ky_n_m).map_err(band_err)?;
            c.add(ix, ix, b.cx_ns_m).map_err(band_err)?;
            c.add(iy, iy, b.cy_ns_m).map_err(band_err)?;
        }
        Ok(FeModel { n_nodes, ndof, m, k, c, g, node_z_m, elements, discs, bearings })
    }

    /// Total shaft mass `sum rho A L`.
    pub fn shaft_mass_kg(&self) -> f64 {
        self.elements.iter().map(BeamElement::mass_kg).sum()
    }

    /// Total disc mass.
    pub fn disc_mass_kg(&self) -> f64 {
        self.discs.iter().map(|d| d.mass_kg).sum()
    }

    /// Dense copies of M, K, C, G (324 x 324 for the default rotor).
    pub fn dense(&self) -> DenseMatrices {
        DenseMatrices { m: self.m.to_dense(), k: self.k.to_dense(), c: self.c.to_dense(), g: self.g.to_dense() }
    }
}

/// Shear deformation of the shaft elements: `Some` for `shaft.beam_theory = "timoshenko"`.
pub fn shaft_shear(spec: &RotorSpec) -> Option<Shear> {
    (spec.shaft.beam_theory == "timoshenko")
        .then(|| Shear::solid_circle(spec.material.shear_modulus_pa, spec.material.poisson_ratio))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Cholesky, SymmetricEigen};

    const RHO: f64 = 7800.0;
    const E: f64 = 2.0e11;
    const D: f64 = 0.01;
    const L: f64 = 0.78;

    fn uniform(n: usize, rotary: bool) -> Vec<BeamElement> {
        (1..=n)
            .map(|node| BeamElement {
                node,
                length_m: L / n as f64,
                diameter_m: D,
                density_kg_m3: RHO,
                youngs_modulus_pa: E,
                rotary_inertia: rotary,
                gyroscopic: true,
                shear: None,
            })
            .collect()
    }

    /// Natural frequencies (rad/s, ascending) of the xz plane with the listed planar DOFs removed.
    fn planar_frequencies(model: &FeModel, fixed: &[usize]) -> Vec<f64> {
        let d = model.dense();
        let keep: Vec<usize> =
            (0..model.n_nodes).flat_map(|n| [4 * n, 4 * n + 3]).filter(|i| !fixed.contains(i)).collect();
        let sub = |a: &DMatrix<f64>| DMatrix::from_fn(keep.len(), keep.len(), |i, j| a[(keep[i], keep[j])]);
        let (m, k) = (sub(&d.m), sub(&d.k));
        let l = Cholesky::new(m).expect("M positive definite").l();
        let li = l.clone().try_inverse().unwrap();
        let a = &li * k * li.transpose();
        let a = (&a + a.transpose()) * 0.5;
        let mut w: Vec<f64> = SymmetricEigen::new(a).eigenvalues.iter().map(|&l| l.max(0.0).sqrt()).collect();
        w.sort_by(|a, b| a.partial_cmp(b).unwrap());
        w
    }

    fn beam_constant() -> f64 {
        let a = std::f64::consts::PI * D * D / 4.0;
        let i = std::f64::consts::PI * D.powi(4) / 64.0;
        (E * i / (RHO * a)).sqrt()
    }

    #[test]
    fn pinned_pinned_beam_converges_to_closed_form() {
        let mut prev = [f64::INFINITY; 4];
        for &n in &[4usize, 8, 16, 32] {
            let model = FeModel::from_elements(uniform(n, false), vec![], vec![]).unwrap();
            let w = planar_frequencies(&model, &[0, 4 * n]);
            for (k, p) in prev.iter_mut().enumerate() {
                let kk = (k + 1) as f64 * std::f64::consts::PI / L;
                let exact = kk * kk * beam_constant();
                let err = (w[k] - exact) / exact;
                // consistent mass: upper bound, error decreasing with refinement (h^4)
                assert!(err > -1e-10, "n = {n}, mode {k}: below the exact value ({err})");
                assert!(err < *p, "n = {n}, mode {k}: error {err} did not shrink from {p}");
                *p = err;
            }
        }
        assert!(prev.iter().all(|&e| e < 3e-5), "32 elements: {prev:?}");
    }

    #[test]
    fn free_free_beam_converges_to_closed_form() {
        let beta_l = [4.730040744862704, 7.853204624095838, 10.995607838001671, 14.137165491257464];
        let mut prev = [f64::INFINITY; 4];
        for &n in &[4usize, 8, 16, 32] {
            let model = FeModel::from_elements(uniform(n, false), vec![], vec![]).unwrap();
            let w = planar_frequencies(&model, &[]);
            // two rigid-body modes per plane
            assert!(w[0] < 1e-3 * w[2] && w[1] < 1e-3 * w[2], "rigid modes {:?}", &w[..3]);
            for (k, p) in prev.iter_mut().enumerate() {
                let exact = (beta_l[k] / L).powi(2) * beam_constant();
                let err = (w[k + 2] - exact) / exact;
                assert!(err > -1e-10 && err < *p, "n = {n}, mode {k}: error {err}, previous {p}");
                *p = err;
            }
        }
        assert!(prev.iter().all(|&e| e < 1e-4), "32 elements: {prev:?}");
    }

    #[test]
    fn rotary_inertia_matches_the_pinned_pinned_rayleigh_beam() {
        // thick beam so that rotary inertia matters: omega^2 = EI k^4 / (rho A + rho I k^2)
        let (dd, ll) = (0.05, 0.3);
        let els: Vec<BeamElement> = (1..=40)
            .map(|node| BeamElement {
                node,
                length_m: ll / 40.0,
                diameter_m: dd,
                density_kg_m3: RHO,
                youngs_modulus_pa: E,
                rotary_inertia: true,
                gyroscopic: true,
                shear: None,
            })
            .collect();
        let model = FeModel::from_elements(els, vec![], vec![]).unwrap();
        let w = planar_frequencies(&model, &[0, 160]);
        let (a, i) = (std::f64::consts::PI * dd * dd / 4.0, std::f64::consts::PI * dd.powi(4) / 64.0);
        for (k, wk) in w.iter().take(3).enumerate() {
            let kk = (k + 1) as f64 * std::f64::consts::PI / ll;
            let exact = (E * i * kk.powi(4) / (RHO * a + RHO * i * kk * kk)).sqrt();
            let euler = (E * i * kk.powi(4) / (RHO * a)).sqrt();
            assert!(((wk - exact) / exact).abs() < 1e-5, "mode {k}: {wk} vs {exact}");
            assert!((euler - exact) / exact > 1e-3, "test must be sensitive to rotary inertia");
        }
    }

    fn default_model() -> FeModel {
        FeModel::assemble(&RotorSpec::default()).unwrap()
    }

    #[test]
    fn matrices_symmetric_definite_and_skew() {
        let model = default_model();
        assert_eq!((model.n_nodes, model.ndof), (81, 324));
        let d = model.dense();
        let sym = |a: &DMatrix<f64>| (a - a.transpose()).abs().max() / a.abs().max();
        assert!(sym(&d.m) < 1e-14 && sym(&d.k) < 1e-14 && sym(&d.c) == 0.0);
        assert!((&d.g + d.g.transpose()).abs().max() == 0.0);
        assert!(d.g.abs().max() > 0.0);
        assert!(Cholesky::new(d.m.clone()).is_some(), "M positive definite");
        assert!(Cholesky::new(d.k.clone()).is_some(), "K with bearings positive definite");
        let ec = SymmetricEigen::new(d.c.clone()).eigenvalues;
        assert!(ec.min() >= 0.0);
        // free shaft: K positive semidefinite with exactly 4 rigid-body modes (2 per plane), measured on the
        // mass-normalised operator so that translations and rotations are on one scale
        let free = FeModel::from_elements(model.elements.clone(), model.discs.clone(), vec![]).unwrap();
        let li = Cholesky::new(d.m.clone()).unwrap().l().try_inverse().unwrap();
        let a = &li * free.k.to_dense() * li.transpose();
        let ek = SymmetricEigen::new((&a + a.transpose()) * 0.5).eigenvalues;
        let mut ek: Vec<f64> = ek.iter().copied().collect();
        ek.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let first_flexible = ek[4];
        assert!(ek[..4].iter().all(|l| l.abs() < 1e-6 * first_flexible), "{:?}", &ek[..6]);
        assert!(first_flexible > 0.0);
    }

    #[test]
    fn mass_totals_are_exact() {
        let spec = RotorSpec::default();
        let model = default_model();
        // closed form: sum over segments rho pi d^2/4 * n_el * le
        let le = 0.78 / 80.0;
        let shaft: f64 = [(4.0, 14e-3), (2.0, 12e-3), (64.0, 10e-3), (2.0, 12e-3), (8.0, 14e-3)]
            .iter()
            .map(|&(n, d)| 7800.0 * std::f64::consts::PI * d * d / 4.0 * n * le)
            .sum();
        let d = model.dense();
        let mut rx = nalgebra::DVector::zeros(model.ndof);
        for n in 1..=model.n_nodes {
            rx[dof(n, Dof::Ux)] = 1.0;
        }
        let total = (rx.transpose() * &d.m * &rx)[(0, 0)];
        let disc = spec.first_disc().unwrap().mass_kg.unwrap();
        assert!((total - shaft - disc).abs() < 1e-12 * total, "{total} vs {}", shaft + disc);
        assert!((model.shaft_mass_kg() - shaft).abs() < 1e-13);
        assert!((model.disc_mass_kg() - disc).abs() < 1e-15);
        // y translation the same
        let mut ry = nalgebra::DVector::zeros(model.ndof);
        for n in 1..=model.n_nodes {
            ry[dof(n, Dof::Uy)] = 1.0;
        }
        assert!(((ry.transpose() * &d.m * &ry)[(0, 0)] - total).abs() < 1e-12 * total);
        // no coupling between the x and y rigid translations
        assert!((rx.transpose() * &d.m * &ry)[(0, 0)].abs() < 1e-15);
    }

    #[test]
    fn rigid_rotation_kinetic_energy_is_exact() {
        // rigid rotation about the y axis through z = 0: u_x = z, theta_y = 1. Its "mass" r^T M r is
        // int rho A z^2 dz + int rho I dz + disc (m z_d^2 + Id), exact for cubic Hermite elements.
        let spec = RotorSpec::default();
        let model = default_model();
        let d = model.dense();
        let mut r = nalgebra::DVector::zeros(model.ndof);
        for n in 1..=model.n_nodes {
            r[dof(n, Dof::Ux)] = model.node_z_m[n - 1];
            r[dof(n, Dof::Ty)] = 1.0;
        }
        let fe = (r.transpose() * &d.m * &r)[(0, 0)];
        let mut exact = 0.0;
        for e in &model.elements {
            let (z0, z1) = (model.node_z_m[e.node - 1], model.node_z_m[e.node]);
            exact += RHO * e.area_m2() * (z1.powi(3) - z0.powi(3)) / 3.0 + RHO * e.second_moment_m4() * e.length_m;
        }
        let sd = spec.first_disc().unwrap();
        let zd = model.node_z_m[sd.node - 1];
        exact += sd.mass_kg.unwrap() * zd * zd + sd.diametral_inertia_kg_m2.unwrap();
        assert!((fe - exact).abs() < 1e-12 * exact, "{fe} vs {exact}");
        // and the same rotation costs no strain energy in the free shaft
        let free = FeModel::from_elements(model.elements.clone(), vec![], vec![]).unwrap();
        let kr = (r.transpose() * free.k.to_dense() * &r)[(0, 0)];
        assert!(kr.abs() < 1e-6, "rigid rotation strain energy {kr}");
    }

    #[test]
    fn disc_and_bearing_entries_sit_on_their_dofs() {
        let spec = RotorSpec::default();
        let model = default_model();
        let (m, id, ip) = spec.disc_properties().unwrap();
        let sd = spec.first_disc().unwrap();
        assert!((m - sd.mass_kg.unwrap()).abs() < 1e-15);
        assert!((id - sd.diametral_inertia_kg_m2.unwrap()).abs() < 1e-18);
        assert!((ip - sd.polar_inertia_kg_m2.unwrap()).abs() < 1e-18);
        let shaft_only = FeModel::from_elements(model.elements.clone(), vec![], vec![]).unwrap();
        let n = sd.node;
        let dm = |a: usize, b: usize| model.m.get(a, b).unwrap() - shaft_only.m.get(a, b).unwrap();
        let dg = |a: usize, b: usize| model.g.get(a, b).unwrap() - shaft_only.g.get(a, b).unwrap();
        assert!((dm(dof(n, Dof::Ux), dof(n, Dof::Ux)) - m).abs() < 1e-13);
        assert!((dm(dof(n, Dof::Tx), dof(n, Dof::Tx)) - id).abs() < 1e-16);
        assert!((dm(dof(n, Dof::Ty), dof(n, Dof::Ty)) - id).abs() < 1e-16);
        assert!((dg(dof(n, Dof::Tx), dof(n, Dof::Ty)) - ip).abs() < 1e-16);
        assert!((dg(dof(n, Dof::Ty), dof(n, Dof::Tx)) + ip).abs() < 1e-16);
        for b in spec.bearings.nodes() {
            let kx = model.k.get(dof(b, Dof::Ux), dof(b, Dof::Ux)).unwrap()
                - shaft_only.k.get(dof(b, Dof::Ux), dof(b, Dof::Ux)).unwrap();
            let ky = model.k.get(dof(b, Dof::Uy), dof(b, Dof::Uy)).unwrap()
                - shaft_only.k.get(dof(b, Dof::Uy), dof(b, Dof::Uy)).unwrap();
            assert!((kx - 5.0e7).abs() < 1e-6 && (ky - 7.0e7).abs() < 1e-6);
            assert_eq!(model.c.get(dof(b, Dof::Ux), dof(b, Dof::Ux)).unwrap(), 500.0);
            assert_eq!(model.c.get(dof(b, Dof::Uy), dof(b, Dof::Uy)).unwrap(), 500.0);
        }
        assert!((model.node_z_m[80] - 0.78).abs() < 1e-12);
    }

    #[test]
    fn yz_plane_mirrors_xz_plane_with_the_sign_convention() {
        // a pure bending deflection u_x = f(z) and the same u_y = f(z) must have equal strain energy when the
        // rotations follow theta_y = +f', theta_x = -f'
        let model = FeModel::from_elements(uniform(10, true), vec![], vec![]).unwrap();
        let d = model.dense();
        let f = |z: f64| (z * 7.0).sin();
        let fp = |z: f64| 7.0 * (z * 7.0).cos();
        let mut qx = nalgebra::DVector::zeros(model.ndof);
        let mut qy = qx.clone();
        for n in 1..=model.n_nodes {
            let z = model.node_z_m[n - 1];
            qx[dof(n, Dof::Ux)] = f(z);
            qx[dof(n, Dof::Ty)] = fp(z);
            qy[dof(n, Dof::Uy)] = f(z);
            qy[dof(n, Dof::Tx)] = -fp(z);
        }
        for a in [&d.k, &d.m] {
            let ex = (qx.transpose() * a * &qx)[(0, 0)];
            let ey = (qy.transpose() * a * &qy)[(0, 0)];
            assert!((ex - ey).abs() < 1e-12 * ex.abs());
            assert!((qx.transpose() * a * &qy)[(0, 0)].abs() < 1e-12 * ex.abs());
        }
    }

    fn timoshenko_beam(n: usize, length_m: f64, diameter_m: f64, shear: Option<Shear>) -> Vec<BeamElement> {
        (1..=n)
            .map(|node| BeamElement {
                node,
                length_m: length_m / n as f64,
                diameter_m,
                density_kg_m3: RHO,
                youngs_modulus_pa: E,
                rotary_inertia: true,
                gyroscopic: true,
                shear,
            })
            .collect()
    }

    const G_STEEL: f64 = 7.69e10;
    const NU_STEEL: f64 = 0.3;

    #[test]
    fn timoshenko_cantilever_tip_deflection_includes_the_shear_term() {
        // a short thick cantilever (L = 2 d) where shear adds ~14 % to the bending deflection
        let (ll, dd, p): (f64, f64, f64) = (0.1, 0.05, 1.0e3);
        let shear = Shear::solid_circle(G_STEEL, NU_STEEL);
        let (a, i) = (std::f64::consts::PI * dd * dd / 4.0, std::f64::consts::PI * dd.powi(4) / 64.0);
        let bending = p * ll.powi(3) / (3.0 * E * i);
        let exact = bending + p * ll / (shear.coefficient * G_STEEL * a);
        assert!((exact - bending) / exact > 0.05, "the case must be one where shear matters");
        let tip = |els: Vec<BeamElement>| {
            let model = FeModel::from_elements(els, vec![], vec![]).unwrap();
            // xz plane, node 1 clamped: keep (u_x, theta_y) of nodes 2..
            let keep: Vec<usize> = (2..=model.n_nodes).flat_map(|n| [dof(n, Dof::Ux), dof(n, Dof::Ty)]).collect();
            let k = model.k.to_dense();
            let kr = DMatrix::from_fn(keep.len(), keep.len(), |r, c| k[(keep[r], keep[c])]);
            let mut f = nalgebra::DVector::zeros(keep.len());
            f[keep.len() - 2] = p;
            kr.lu().solve(&f).unwrap()[keep.len() - 2]
        };
        for n in [1, 4] {
            let t = tip(timoshenko_beam(n, ll, dd, Some(shear)));
            assert!(((t - exact) / exact).abs() < 1e-10, "{n} elements: {t} vs {exact}");
        }
        let eb = tip(timoshenko_beam(4, ll, dd, None));
        assert!(((eb - bending) / bending).abs() < 1e-10 && (exact - eb) / exact > 0.05, "{eb} vs {bending}");
        assert!((shear.coefficient - 6.0 * 1.3 / 8.8).abs() < 1e-15);
    }

    #[test]
    fn timoshenko_pinned_pinned_frequencies_match_the_closed_form() {
        // rho A w_tt = kappa G A (w'' - psi'), rho I psi_tt = E I psi'' + kappa G A (w' - psi); with
        // w = W sin(k z), psi = Psi cos(k z), k = n pi / L:
        // (kappa G A k^2 - rho A w^2)(E I k^2 + kappa G A - rho I w^2) = (kappa G A k)^2, lower root
        let (ll, dd) = (0.3f64, 0.05f64);
        let shear = Shear::solid_circle(G_STEEL, NU_STEEL);
        let (a, i) = (std::f64::consts::PI * dd * dd / 4.0, std::f64::consts::PI * dd.powi(4) / 64.0);
        let kga = shear.coefficient * G_STEEL * a;
        let k = |m: usize| (m + 1) as f64 * std::f64::consts::PI / ll;
        let exact = |m: usize| {
            let k = k(m);
            let (qa, qb, qc) = (
                RHO * a * RHO * i,
                -(RHO * a * (E * i * k * k + kga) + RHO * i * kga * k * k),
                kga * E * i * k.powi(4),
            );
            ((-qb - (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa)).sqrt()
        };
        let errors = |n: usize| {
            let model = FeModel::from_elements(timoshenko_beam(n, ll, dd, Some(shear)), vec![], vec![]).unwrap();
            let w = planar_frequencies(&model, &[0, 4 * n]);
            (0..3).map(|m| (w[m] - exact(m)) / exact(m)).collect::<Vec<f64>>()
        };
        // the consistent Timoshenko element converges as h^2 here (the errors quarter per halving)
        let (e40, e80) = (errors(40), errors(80));
        for m in 0..3 {
            assert!(e80[m].abs() < 2e-4, "mode {m}: 80 elements {:e} from the closed form", e80[m]);
            assert!(e80[m].abs() < e40[m].abs() / 3.0, "mode {m}: {:e} -> {:e} does not converge", e40[m], e80[m]);
        }
        // mode 3 is one where shear matters: the Rayleigh beam (rotary inertia, no shear) is > 5 % stiffer
        let rayleigh = (E * i * k(2).powi(4) / (RHO * a + RHO * i * k(2) * k(2))).sqrt();
        assert!((rayleigh - exact(2)) / exact(2) > 0.05, "{rayleigh} vs {}", exact(2));
    }

    #[test]
    fn timoshenko_without_shear_flexibility_is_the_euler_bernoulli_element() {
        // a huge shear modulus: Phi -> 0 through the Timoshenko formulas, not through the Phi = 0 shortcut
        let stiff = Shear { shear_modulus_pa: 1e30, coefficient: 0.886 };
        let (t, e) = (timoshenko_beam(1, 0.2, 0.02, Some(stiff))[0], timoshenko_beam(1, 0.2, 0.02, None)[0]);
        assert!(t.shear_parameter() > 0.0 && t.shear_parameter() < 1e-15);
        for (a, b) in
            [(t.stiffness(), e.stiffness()), (t.mass(), e.mass()), (t.gyroscopic_matrix(), e.gyroscopic_matrix())]
        {
            let scale = b.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
            for (ra, rb) in a.iter().zip(&b) {
                for (x, y) in ra.iter().zip(rb) {
                    assert!((x - y).abs() <= 1e-12 * scale, "{x} vs {y}");
                }
            }
        }
    }

    #[test]
    fn the_spec_selects_the_timoshenko_element() {
        let eb = RotorSpec::default();
        let ti =
            RotorSpec::from_toml_overrides("[shaft]\nbeam_theory = \"timoshenko\"\nshear_effects = true\n").unwrap();
        let (me, mt) = (FeModel::assemble(&eb).unwrap(), FeModel::assemble(&ti).unwrap());
        assert!(me.elements.iter().all(|e| e.shear.is_none()));
        let kappa = 6.0 * 1.3 / 8.8;
        assert!(mt.elements.iter().all(|e| e.shear == Some(Shear { shear_modulus_pa: 7.69e10, coefficient: kappa })));
        // the slender shaft (L / d ~ 80) barely shears: the same rigid-translation mass, a stiffness a fraction of
        // a percent lower
        let mut rx = nalgebra::DVector::zeros(me.ndof);
        for n in 1..=me.n_nodes {
            rx[dof(n, Dof::Ux)] = 1.0;
        }
        let mass = |m: &FeModel| (rx.transpose() * m.m.to_dense() * &rx)[(0, 0)];
        assert!((mass(&me) - mass(&mt)).abs() < 1e-12 * mass(&me));
        let first = |m: FeModel| {
            let lr = crate::analysis::LinearRotor::from_model(m, 40, 0.0, 48, (48, 0.0, 0.0)).unwrap();
            lr.omega_rad_s[0]
        };
        let (we, wt) = (first(me), first(mt));
        assert!(wt < we && (we - wt) / we < 1e-2, "first mode {we} (Euler-Bernoulli) vs {wt} (Timoshenko)");
        assert!(RotorSpec::from_toml_overrides("[shaft]\nshear_effects = true\n").is_err());
    }

    #[test]
    fn bad_element_lists_are_errors() {
        assert!(FeModel::from_elements(vec![], vec![], vec![]).is_err());
        let d = DiscElement { node: 12, mass_kg: 1.0, diametral_inertia_kg_m2: 1.0, polar_inertia_kg_m2: 1.0 };
        assert!(FeModel::from_elements(uniform(10, true), vec![d], vec![]).is_err());
    }
}
