//! The slab as a stiff system for the Rosenbrock-W integrator: right-hand side, the W-method's
//! structured Jacobian (diagonal reaction blocks, tridiagonal diffusion blocks) and its O(n)
//! factorisation and solve (Thomas' algorithm per block).

use super::super::stiff::StiffSystem;
use super::kinetics::{df_order, f_order};
use super::slab::SlabModel;

/// The wall model, one slab, as a stiff system.
/// State: `[β_0(cells)…, β_{m−1}(cells), c_0(cells)…, c_{m−1}(cells), e, τ, σ]`, `e` the mass
/// escaped from the bulk (fraction of the bulk), `τ` the oxidation time at the reference
/// temperature (s), `σ` the unoxidised share of the surface zone.
pub(super) struct Slab {
    pub(super) m: SlabModel,
    // Jacobian pieces, per component: ∂β̇/∂β (diagonal), ∂ċ/∂β (diagonal), the diffusion
    // operator's diagonal and off-diagonal, and ∂ė/∂c_i(last cell).
    j_bb: Vec<f64>,
    /// Wicking coupling of face j+½ in the β block (per species; zero in air).
    b_off: Vec<f64>,
    j_cb: Vec<f64>,
    j_diag: Vec<f64>,
    /// Off-diagonal coupling of face j+½ (per species, `cells` entries, the last unused).
    a_off: Vec<f64>,
    j_ec: Vec<f64>,
    open: Vec<f64>,
    // Factorisation
    gamma: f64,
    b_prime: Vec<f64>,
    b_denom: Vec<f64>,
    /// ∂ė/∂β_i(last cell) from wicking.
    j_eb: Vec<f64>,
    /// ∂σ̇/∂σ.
    j_sigma: f64,
    c_prime: Vec<f64>,
    denom: Vec<f64>,
}

fn m_cells(nb: usize, nc: usize) -> usize {
    nb / nc.max(1)
}

/// Factors `I − γ·T` for a symmetric tridiagonal `T` (diagonal `diag`, couplings `off[j]`
/// between j and j+1); `false` if a pivot vanishes.
fn thomas_factor(
    gamma: f64,
    diag: &[f64],
    off: &[f64],
    denom: &mut [f64],
    prime: &mut [f64],
) -> bool {
    let n = diag.len();
    let mut prev = 0.0;
    for j in 0..n {
        let lower = if j > 0 { -gamma * off[j - 1] } else { 0.0 };
        let den = 1.0 - gamma * diag[j] - lower * prev;
        if den == 0.0 || !den.is_finite() {
            return false;
        }
        denom[j] = den;
        prev = if j + 1 < n {
            -gamma * off[j] / den
        } else {
            0.0
        };
        prime[j] = prev;
    }
    true
}

/// Solves with a [`thomas_factor`] factorisation, in place.
fn thomas_solve(gamma: f64, off: &[f64], denom: &[f64], prime: &[f64], b: &mut [f64]) {
    let n = b.len();
    let mut prev = 0.0;
    for j in 0..n {
        let lower = if j > 0 { -gamma * off[j - 1] } else { 0.0 };
        prev = (b[j] - lower * prev) / denom[j];
        b[j] = prev;
    }
    for j in (0..n.saturating_sub(1)).rev() {
        b[j] -= prime[j] * b[j + 1];
    }
}

/// Face coefficient between cells of openings `a` and `b` (harmonic mean: series resistance).
fn face_open(a: f64, b: f64) -> f64 {
    2.0 * a * b / (a + b)
}

impl Slab {
    pub(super) fn new(m: SlabModel) -> Slab {
        let nc = m.rates.len();
        let nb = nc * m.cells;
        Slab {
            m,
            j_bb: vec![0.0; nb],
            b_off: vec![0.0; nb],
            j_cb: vec![0.0; nb],
            j_diag: vec![0.0; nb],
            a_off: vec![0.0; nb],
            j_ec: vec![0.0; nc],
            open: vec![1.0; m_cells(nb, nc)],
            gamma: 0.0,
            b_prime: vec![0.0; nb],
            b_denom: vec![0.0; nb],
            j_eb: vec![0.0; nc],
            j_sigma: 0.0,
            c_prime: vec![0.0; nb],
            denom: vec![0.0; nb],
        }
    }
}

impl StiffSystem for Slab {
    fn dim(&self) -> usize {
        self.m.dim()
    }

    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        let md = &self.m;
        let n = md.cells;
        let nc = md.rates.len();
        let cs = nc * n;
        let temp = md.piece.temp_k(t);
        let d = md.diffusivity(temp);
        let ft = md.transport_factor(temp);
        let tau = y[2 * cs + 1];
        md.opening(y, &mut self.open);
        let open = &self.open;
        let mut escape = 0.0;
        for (i, (r, k)) in md.rates.iter().zip(md.rate_constants(temp)).enumerate() {
            let a = r.mobility * d / (md.dx_mm * md.dx_mm);
            let c = &y[cs + i * n..cs + (i + 1) * n];
            for j in 0..n {
                let rr = k * f_order(y[i * n + j], r.order);
                dy[i * n + j] = -rr;
                dy[cs + i * n + j] = r.w * rr;
            }
            if md.d_wick > 0.0 {
                let aw = r.mobility * md.d_wick * ft / (md.dx_mm * md.dx_mm);
                let b = &y[i * n..(i + 1) * n];
                for j in 0..n.saturating_sub(1) {
                    let q = aw * (b[j + 1] - b[j]);
                    dy[i * n + j] += q;
                    dy[i * n + j + 1] -= q;
                }
                let gw = 2.0 * r.mobility * md.d_wick * ft / md.dx_mm;
                let wick = gw * b[n - 1];
                dy[i * n + n - 1] -= wick / md.dx_mm;
                escape += r.w * wick;
            }
            for j in 0..n.saturating_sub(1) {
                let q = a * face_open(open[j], open[j + 1]) * (c[j + 1] - c[j]);
                dy[cs + i * n + j] += q;
                dy[cs + i * n + j + 1] -= q;
            }
            let g = md.surface_conductance(
                r.mobility * d * open[n - 1],
                md.skin_resistance(temp, tau, open[n - 1], r.mobility),
            );
            let flux = g * c[n - 1];
            dy[cs + i * n + n - 1] -= flux / md.dx_mm;
            escape += flux;
        }
        dy[2 * cs] = escape / md.thickness_mm;
        dy[2 * cs + 1] = md.transport_factor(temp);
        dy[2 * cs + 2] = -md.ox_rate(temp) * y[2 * cs + 2];
    }

    /// The W-method's Jacobian: exact in the concentrations and in each reaction, without the
    /// (weak) dependence of the diffusivity on the local conversion and of the skin on τ.
    fn jacobian(&mut self, t: f64, y: &[f64]) {
        let n = self.m.cells;
        let nc = self.m.rates.len();
        let temp = self.m.piece.temp_k(t);
        let ks: Vec<f64> = self.m.rate_constants(temp).collect();
        let d = self.m.diffusivity(temp);
        let tau = y[2 * nc * n + 1];
        self.j_sigma = -self.m.ox_rate(temp);
        self.m.opening(y, &mut self.open);
        for i in 0..nc {
            let r = self.m.rates[i];
            for j in 0..n {
                let dr = ks[i] * df_order(y[i * n + j], r.order);
                self.j_bb[i * n + j] = -dr;
                self.j_cb[i * n + j] = r.w * dr;
                self.b_off[i * n + j] = 0.0;
            }
            self.j_eb[i] = 0.0;
            if self.m.d_wick > 0.0 {
                let ft = self.m.transport_factor(temp);
                let aw = r.mobility * self.m.d_wick * ft / (self.m.dx_mm * self.m.dx_mm);
                for j in 0..n.saturating_sub(1) {
                    self.b_off[i * n + j] = aw;
                    self.j_bb[i * n + j] -= aw;
                    self.j_bb[i * n + j + 1] -= aw;
                }
                let gw = 2.0 * r.mobility * self.m.d_wick * ft / self.m.dx_mm;
                self.j_bb[i * n + n - 1] -= gw / self.m.dx_mm;
                self.j_eb[i] = r.w * gw / self.m.thickness_mm;
            }
            let a = r.mobility * d / (self.m.dx_mm * self.m.dx_mm);
            for j in 0..n {
                self.j_diag[i * n + j] = 0.0;
            }
            for j in 0..n.saturating_sub(1) {
                let q = a * face_open(self.open[j], self.open[j + 1]);
                self.a_off[i * n + j] = q;
                self.j_diag[i * n + j] -= q;
                self.j_diag[i * n + j + 1] -= q;
            }
            let g = self.m.surface_conductance(
                r.mobility * d * self.open[n - 1],
                self.m
                    .skin_resistance(temp, tau, self.open[n - 1], r.mobility),
            );
            self.j_diag[i * n + n - 1] -= g / self.m.dx_mm;
            self.j_ec[i] = g / self.m.thickness_mm;
        }
    }

    fn factor(&mut self, gamma: f64) -> bool {
        self.gamma = gamma;
        let n = self.m.cells;
        // Both blocks of each species are tridiagonal (the β one diagonal in air): Thomas.
        for i in 0..self.m.rates.len() {
            if !thomas_factor(
                gamma,
                &self.j_bb[i * n..(i + 1) * n],
                &self.b_off[i * n..(i + 1) * n],
                &mut self.b_denom[i * n..(i + 1) * n],
                &mut self.b_prime[i * n..(i + 1) * n],
            ) {
                return false;
            }
        }
        for i in 0..self.m.rates.len() {
            let mut prev_cp = 0.0;
            for j in 0..n {
                let b = 1.0 - gamma * self.j_diag[i * n + j];
                let lower = if j > 0 {
                    -gamma * self.a_off[i * n + j - 1]
                } else {
                    0.0
                };
                let den = b - lower * prev_cp;
                if den == 0.0 || !den.is_finite() {
                    return false;
                }
                self.denom[i * n + j] = den;
                prev_cp = if j + 1 < n {
                    -gamma * self.a_off[i * n + j] / den
                } else {
                    0.0
                };
                self.c_prime[i * n + j] = prev_cp;
            }
        }
        true
    }

    fn solve(&mut self, b: &mut [f64]) {
        let n = self.m.cells;
        let nc = self.m.rates.len();
        let cs = nc * n;
        let g = self.gamma;
        let mut e_add = 0.0;
        for i in 0..nc {
            thomas_solve(
                g,
                &self.b_off[i * n..(i + 1) * n],
                &self.b_denom[i * n..(i + 1) * n],
                &self.b_prime[i * n..(i + 1) * n],
                &mut b[i * n..(i + 1) * n],
            );
            e_add += self.j_eb[i] * b[i * n + n - 1];
        }
        for i in 0..nc {
            let base = cs + i * n;
            for j in 0..n {
                b[base + j] += g * self.j_cb[i * n + j] * b[i * n + j];
            }
            let mut prev = 0.0;
            for j in 0..n {
                let lower = if j > 0 {
                    -g * self.a_off[i * n + j - 1]
                } else {
                    0.0
                };
                prev = (b[base + j] - lower * prev) / self.denom[i * n + j];
                b[base + j] = prev;
            }
            for j in (0..n.saturating_sub(1)).rev() {
                b[base + j] -= self.c_prime[i * n + j] * b[base + j + 1];
            }
            e_add += self.j_ec[i] * b[base + n - 1];
        }
        b[2 * cs] += g * e_add;
        b[2 * cs + 2] /= 1.0 - g * self.j_sigma;
    }
}

#[cfg(test)]
mod tests {
    use super::super::slab::Surface;
    use super::*;
    use crate::thermal::ThermalMaterial;
    use crate::thermal::program::FurnaceProgram;

    /// The structured (diagonal + tridiagonal) solve against a dense LU of a finite-difference
    /// Jacobian, in air and in a powder bed (tridiagonal β block). Without pore opening the
    /// W-method's Jacobian is exact, so the two must agree.
    #[test]
    fn structured_solve_matches_dense_solve() {
        let mut m = ThermalMaterial::study();
        m.debinding.pore_opening_ln_gain = 0.0;
        let tl = FurnaceProgram::tga_5c_per_min().timeline();
        for bed in [false, true] {
            let mut model = SlabModel::new(
                &m.debinding,
                0.8,
                Surface::for_params(&m.debinding, bed),
                5,
                tl.pieces[0],
            );
            if bed {
                model = model.with_wicking(1e-3);
            }
            let mut s = Slab::new(model);
            let n = s.dim();
            let y: Vec<f64> = (0..n)
                .map(|i| 0.3 + 0.5 * ((i * 7 % 11) as f64 / 11.0))
                .collect();
            let t = 3000.0;
            s.jacobian(t, &y);
            let mut jd = nalgebra::DMatrix::zeros(n, n);
            let mut f0 = vec![0.0; n];
            let mut f1 = vec![0.0; n];
            s.rhs(t, &y, &mut f0);
            for k in 0..n {
                let mut yp = y.clone();
                let h = 1e-7;
                yp[k] += h;
                s.rhs(t, &yp, &mut f1);
                for i in 0..n {
                    jd[(i, k)] = (f1[i] - f0[i]) / h;
                }
            }
            let gamma = 37.0;
            let a = nalgebra::DMatrix::identity(n, n) - &jd * gamma;
            let b: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
            let xd = a
                .lu()
                .solve(&nalgebra::DVector::from_vec(b.clone()))
                .unwrap();
            assert!(s.factor(gamma));
            let mut xs = b;
            s.solve(&mut xs);
            for i in 0..n {
                assert!(
                    (xs[i] - xd[i]).abs() < 1e-5 * xd[i].abs().max(1.0),
                    "bed {bed}, {i}: {} vs {}",
                    xs[i],
                    xd[i]
                );
            }
        }
    }
}
