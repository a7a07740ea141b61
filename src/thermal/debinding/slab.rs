//! The wall model of one wall class: a slab of thickness `L` vented at one face, its binder
//! components, the species they release, transport (diffusion, pore opening, the surface skin
//! or the powder bed) and what a sample of its state means (loss, rate, gas at the centre).

use super::super::material::DebindingParams;
use super::super::program::{KELVIN_OFFSET, Piece};
use super::GAS_CONSTANT_J_PER_MOL_K;
use super::kinetics::Rate;

/// How the vented surface lets the species out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Surface {
    /// An oxidised skin whose resistance grows by `growth` (s/mm) per second of oxidation time at
    /// the reference temperature.
    GrowingSkin { growth_s_per_mm_per_s: f64 },
    /// A fixed mass-transfer coefficient at the reference temperature, mm/s.
    Fixed { h_ref_mm_per_s: f64 },
    /// A perfect sink (concentration zero at the surface).
    Sink,
}

impl Surface {
    pub fn for_params(p: &DebindingParams, powder_bed: bool) -> Surface {
        if powder_bed {
            let h = p.powder_bed_transfer_mm_per_min;
            if h.is_infinite() {
                Surface::Sink
            } else {
                Surface::Fixed {
                    h_ref_mm_per_s: h / 60.0,
                }
            }
        } else {
            Surface::GrowingSkin {
                growth_s_per_mm_per_s: p.skin_resistance_growth_min_per_mm_per_h * 60.0 / 3600.0,
            }
        }
    }
}

/// The wall model's fixed data (kinetics, geometry, transport, the current temperature law).
#[derive(Clone, Debug)]
pub(super) struct SlabModel {
    pub(super) rates: Vec<Rate>,
    pub(super) cells: usize,
    pub(super) dx_mm: f64,
    pub(super) thickness_mm: f64,
    pub(super) d_ref: f64,
    pub(super) t_ref_k: f64,
    pub(super) ed_over_r: f64,
    /// ln of the transport gain once all binder is gone (pore opening).
    pub(super) kappa: f64,
    pub(super) surface: Surface,
    /// Melt wicking diffusivity into a powder bed, mm²/s (0 in air).
    pub(super) d_wick: f64,
    /// Share of the wall in the oxidised surface zone (0 in a powder bed) and the zone's
    /// oxidation kinetics.
    pub(super) zone: f64,
    pub(super) ox_ln_a: f64,
    pub(super) ox_ea_over_r: f64,
    /// Organic share of the feedstock (what the zone holds), fraction.
    pub(super) organic: f64,
    pub(super) piece: Piece,
}

impl SlabModel {
    pub(super) fn new(
        params: &DebindingParams,
        thickness_mm: f64,
        surface: Surface,
        cells: usize,
        piece: Piece,
    ) -> SlabModel {
        let rates = params
            .components
            .iter()
            .map(|c| Rate {
                w: c.mass_pct / 100.0,
                ln_a: c.ln_a_per_s,
                ea_over_r: c.activation_kj_per_mol * 1e3 / GAS_CONSTANT_J_PER_MOL_K,
                order: c.order,
                gas: c.gas_forming,
                mobility: c.mobility,
            })
            .collect::<Vec<_>>();
        SlabModel {
            rates,
            cells,
            dx_mm: thickness_mm / cells as f64,
            thickness_mm,
            d_ref: params.diffusivity_mm2_per_min / 60.0,
            t_ref_k: params.diffusivity_ref_c + KELVIN_OFFSET,
            ed_over_r: params.transport_activation_kj_per_mol * 1e3 / GAS_CONSTANT_J_PER_MOL_K,
            kappa: params.pore_opening_ln_gain,
            surface,
            d_wick: 0.0,
            zone: (params.skin_depth_mm / thickness_mm).min(1.0),
            ox_ln_a: params.skin_oxidation_ln_a_per_s,
            ox_ea_over_r: params.skin_oxidation_activation_kj_per_mol * 1e3
                / GAS_CONSTANT_J_PER_MOL_K,
            organic: params.components.iter().map(|c| c.mass_pct / 100.0).sum(),
            piece,
        }
    }

    pub(super) fn ox_rate(&self, temp_k: f64) -> f64 {
        (self.ox_ln_a - self.ox_ea_over_r / temp_k).exp()
    }

    /// The same wall buried in a powder bed that wicks the melt (diffusivity at the reference
    /// temperature, mm²/s; it follows the transport activation).
    pub(super) fn with_wicking(mut self, d_wick_ref_mm2_per_s: f64) -> Self {
        self.d_wick = d_wick_ref_mm2_per_s;
        // Buried in alumina powder, the surface does not oxidise into a skin.
        self.zone = 0.0;
        self
    }

    /// Pore-opening factor `exp(κ·φ)` of each cell, φ its converted share of the binder.
    pub(super) fn opening(&self, y: &[f64], out: &mut [f64]) {
        let n = self.cells;
        let total: f64 = self.rates.iter().map(|r| r.w).sum();
        for (j, o) in out.iter_mut().enumerate().take(n) {
            let left: f64 = self
                .rates
                .iter()
                .enumerate()
                .map(|(i, r)| r.w * y[i * n + j].clamp(0.0, 1.0))
                .sum();
            let phi = if total > 0.0 { 1.0 - left / total } else { 1.0 };
            *o = (self.kappa * phi).exp();
        }
    }

    pub(super) fn dim(&self) -> usize {
        2 * self.rates.len() * self.cells + 3
    }

    pub(super) fn transport_factor(&self, temp_k: f64) -> f64 {
        (-self.ed_over_r * (1.0 / temp_k - 1.0 / self.t_ref_k)).exp()
    }

    /// Reference diffusivity at `temp_k`, mm²/s, before pore opening and mobility.
    pub(super) fn diffusivity(&self, temp_k: f64) -> f64 {
        self.d_ref * self.transport_factor(temp_k)
    }

    /// Skin resistance 1/h (s/mm) for a species of `mobility` at oxidation time `tau_s`, with
    /// the surface cell's pore-opening factor `open`.
    pub(super) fn skin_resistance(&self, temp_k: f64, tau_s: f64, open: f64, mobility: f64) -> f64 {
        let f = self.transport_factor(temp_k) * open * mobility;
        match self.surface {
            Surface::GrowingSkin {
                growth_s_per_mm_per_s,
            } => growth_s_per_mm_per_s * tau_s.max(0.0) / f,
            Surface::Fixed { h_ref_mm_per_s } => 1.0 / (h_ref_mm_per_s * f),
            Surface::Sink => 0.0,
        }
    }

    /// Surface conductance (mm/s) of the last half cell (diffusivity `d`) plus the skin.
    pub(super) fn surface_conductance(&self, d: f64, skin_resistance: f64) -> f64 {
        1.0 / (0.5 * self.dx_mm / d + skin_resistance)
    }

    pub(super) fn rate_constants(&self, temp_k: f64) -> impl Iterator<Item = f64> + '_ {
        self.rates
            .iter()
            .map(move |r| (r.ln_a - r.ea_over_r / temp_k).exp())
    }

    /// Binder not yet converted plus released but still inside, fractions of the wall.
    pub(super) fn inventory(&self, y: &[f64]) -> (f64, f64) {
        let n = self.cells;
        let m = self.rates.len();
        let cs = m * n;
        let bulk: f64 = self
            .rates
            .iter()
            .enumerate()
            .map(|(i, r)| r.w * y[i * n..(i + 1) * n].iter().sum::<f64>() / n as f64)
            .sum();
        let sigma = y[2 * cs + 2];
        let retained = y[cs..cs + m * n].iter().sum::<f64>() / n as f64;
        (
            (1.0 - self.zone) * bulk + self.zone * self.organic * sigma,
            (1.0 - self.zone) * retained,
        )
    }

    pub(super) fn sample(&self, t: f64, y: &[f64]) -> ClassSample {
        let temp = self.piece.temp_k(t);
        let n = self.cells;
        let m = self.rates.len();
        let cs = m * n;
        let d0 = self.diffusivity(temp);
        let tau = y[2 * cs + 1];
        let sigma = y[2 * cs + 2];
        let mut open = vec![0.0; n];
        self.opening(y, &mut open);
        let l = self.thickness_mm;
        let rate: f64 = self
            .rates
            .iter()
            .enumerate()
            .map(|(i, r)| {
                self.surface_conductance(
                    r.mobility * d0 * open[n - 1],
                    self.skin_resistance(temp, tau, open[n - 1], r.mobility),
                ) * y[cs + i * n + n - 1].max(0.0)
            })
            .sum::<f64>()
            / l;
        let (unconverted, retained) = self.inventory(y);
        ClassSample {
            time_s: t,
            temp_k: temp,
            loss: y[2 * cs],
            rate_per_s: rate.max(0.0),
            unconverted,
            retained,
            centre_gas: self
                .rates
                .iter()
                .enumerate()
                .filter(|(_, r)| r.gas)
                .map(|(i, _)| y[cs + i * n].max(0.0))
                .sum(),
        }
        .with_zone(
            self.zone,
            self.organic * (1.0 - sigma),
            self.organic * self.ox_rate(temp) * sigma.max(0.0),
        )
    }
}

/// One output sample of one wall class (fractions of the part mass).
#[derive(Clone, Copy, Debug, Default)]
pub struct ClassSample {
    pub time_s: f64,
    pub temp_k: f64,
    /// Escaped mass, fraction of the green mass.
    pub loss: f64,
    /// Escape rate, fraction per s.
    pub rate_per_s: f64,
    /// Binder not yet converted, fraction.
    pub unconverted: f64,
    /// Released but still inside, fraction.
    pub retained: f64,
    /// Gas (gas-forming species) held at the wall's centre, fraction of the local mass.
    pub centre_gas: f64,
}

impl ClassSample {
    /// Mixes the bulk's loss and rate with the surface zone's (share `zone`).
    pub(super) fn with_zone(mut self, zone: f64, zone_loss: f64, zone_rate: f64) -> Self {
        self.loss = (1.0 - zone) * self.loss + zone * zone_loss;
        self.rate_per_s = (1.0 - zone) * self.rate_per_s + zone * zone_rate;
        self
    }
}
