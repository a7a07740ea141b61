//! The compression's lattice, released layer by layer so that no body falls farther than a
//! safe drop height (issue 16).
//!
//! SPEC §4 puts every body of a compression on a lattice (sites one particle length plus
//! 1.5 dp apart) and lets it fall. For compact bodies the lattice is little taller than the
//! bed; for slender ones it is many times taller: a star of L/dp 11 fills 1.3 % of its lattice
//! cell, so the 1,100 stars of `validate --shape star --ar 11 --dp 5 --scene compress` stacked
//! 8 m high, their top layers hit the bed at 12.5 m/s and one tip-to-tip impact overlapped
//! 0.30 dp, a blow-up. An impact's overlap `δ = v·sqrt(m_tip/k)` is set by its speed and the
//! contact stiffness, not by the time step, so no dt cures it.
//!
//! The cure keeps SPEC's lattice and its draws (sites, sizes, orientations and velocities, in
//! order) and only holds layers back: layer `k` is released once it fits above every body
//! already present, at its lattice height or lowered to at most the safe drop height above the
//! bed's top (the highest body that has landed). The safe drop height is that of a fall whose
//! central impact between the two heaviest bodies overlaps the scene's
//! `release_impact_overlap_dp` (0.3 dp: the blow-up limit, which this worst case overestimates
//! about twofold), and at least the lattice gap. A lattice lower than that height is
//! released whole at t = 0: SPEC's protocol, unchanged.

use super::BodySpec;
use super::insertion::LatticeFill;
use super::profile::{RELEASE_IMPACT_OVERLAP_DP_DEFAULT, SceneConfig};
use super::run::SceneRun;
use crate::dem::Vec3;
use crate::error::Result;
use serde::{Deserialize, Serialize};

/// Steps between two checks for a layer to release (a check costs one pass over the bodies).
pub const RELEASE_CHECK_STEPS: u64 = 20;

/// Where the staged release is (part of the checkpointed scene state).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ReleaseState {
    /// Time each released layer was released at, s (one entry per layer released so far).
    pub release_s: Vec<f64>,
    /// How far the last released layer was lowered below its lattice height, m.
    pub last_lowered_m: f64,
    /// The bed's top at the last check, m (0: the floor). It only rises (see
    /// [`SceneRun::release_lattice_layers`]).
    pub bed_top_m: f64,
}

impl ReleaseState {
    /// Layers released so far.
    pub fn layers(&self) -> usize {
        self.release_s.len()
    }

    /// Layers released after t = 0 (0: SPEC's lattice, released whole).
    pub fn staged_layers(&self) -> usize {
        self.release_s.iter().filter(|&&t| t > 0.0).count()
    }
}

/// The numbers of a staged release, derived from the scene (not stored).
#[derive(Clone, Copy, Debug)]
pub struct ReleasePlan {
    /// Largest fall of a layer's lowest point onto the bed's top, m.
    pub drop_height_m: f64,
    /// Free-fall impact speed at the top of SPEC's whole lattice, m/s (for the note).
    pub lattice_impact_m_per_s: f64,
}

/// Speed change, m/s, that tells a body that has touched something from one in free fall
/// (free flight under gravity is integrated exactly to rounding).
pub const LANDED_DV_M_PER_S: f64 = 0.01;

/// The drop height at which a central impact between the two heaviest bodies, arriving with
/// the lattice's largest random speed on top of the fall, overlaps
/// `release_impact_overlap_dp`·dp:
/// `v = limit·dp·sqrt(k/m_ij)` with the pair spring `kn/2` (SPEC §4) and `m_ij = m/2`.
/// Damping is ignored (it only lowers the overlap); a body struck off its centre responds with
/// less mass and overlaps less.
pub fn safe_drop_height_m(cfg: &SceneConfig, spec: &BodySpec) -> f64 {
    let poly = cfg.particles.polydispersity;
    let m_max = spec.templates.iter().map(|t| t.mass_kg).fold(0.0, f64::max) * (1.0 + poly).powi(3);
    let (limit_dp, vm) = cfg
        .compress()
        .map_or((RELEASE_IMPACT_OVERLAP_DP_DEFAULT, 0.0), |c| {
            (c.release_impact_overlap_dp, c.speed_max_m_per_s)
        });
    let k_pair = 0.5 * cfg.law().kn_n_per_m;
    let dp = spec.dp_min_m() * (1.0 - poly);
    let v_allow = limit_dp * dp * (k_pair / (0.5 * m_max)).sqrt();
    let v_fall = (v_allow - vm * 3f64.sqrt()).max(0.0);
    v_fall * v_fall / (2.0 * cfg.time.gravity_m_per_s2.max(1e-9))
}

/// The plan of the staged release of `fill`.
pub fn plan(cfg: &SceneConfig, spec: &BodySpec, fill: &LatticeFill) -> ReleasePlan {
    let g = cfg.time.gravity_m_per_s2.max(1e-9);
    // Never less than the lattice gap, so that a layer fits above a bed at rest. Heavy, slender
    // bodies reach this floor (at SPEC's kn even the lattice's random speeds alone overlap
    // them more than 0.05 dp); their impacts are measured in docs/dem.md.
    let drop = safe_drop_height_m(cfg, spec).max(fill.gap_m);
    ReleasePlan {
        drop_height_m: drop,
        lattice_impact_m_per_s: (2.0 * g * fill.top_m).sqrt(),
    }
}

/// True when `fill`'s layers go as blocks: a drop height of two lattice spacings or more (a
/// check then waits until half the band below the drop height is free, see [`Round`]).
pub fn is_block(plan: &ReleasePlan, fill: &LatticeFill) -> bool {
    plan.drop_height_m >= 2.0 * fill.spacing_m
}

/// One check's releases: where each layer it lets go is put. The same rule serves aggfab's run
/// and the LAMMPS deck's plan (its release at t = 0) and script.
#[derive(Clone, Copy, Debug)]
pub struct Round {
    /// The bed's top at this check, m.
    pub bed_top_m: f64,
    /// Top of everything present, m (with the layers this check released, at their reach).
    pub all_top_m: f64,
    pub drop_height_m: f64,
    pub gap_m: f64,
    pub reach_m: f64,
    /// A block release (a drop height of two lattice spacings or more).
    pub block: bool,
    /// How far this check lowered its first layer (a block keeps its spacing), m.
    lower_m: Option<f64>,
}

impl Round {
    pub fn new(plan: &ReleasePlan, fill: &LatticeFill, bed_top_m: f64, all_top_m: f64) -> Round {
        Round {
            bed_top_m,
            all_top_m,
            drop_height_m: plan.drop_height_m,
            gap_m: fill.gap_m,
            reach_m: fill.reach_m,
            block: is_block(plan, fill),
            lower_m: None,
        }
    }

    /// How far the next layer, whose sites reach down to `site_bottom_m`, goes lowered, or
    /// None: it waits for a later check. A layer goes once it clears everything present by
    /// half the gap and its lowest point is at most the drop height above the bed's top. One
    /// at a time, a layer is lowered to that height. A block's first layer is lowered to just
    /// clear everything present (at t = 0, when nothing is, it stays at its site), and the
    /// layers after it keep their lattice spacing, as many as fit under the drop height.
    /// Lowered each to the drop height, the second would sit on the first, and only one layer
    /// would go per check that the free-band rule lets through (the 11,000-star study
    /// lattice: 9 layers at 0.81 s, none more by 1.36 s; 2026-12-25).
    pub fn place(&mut self, site_bottom_m: f64) -> Option<f64> {
        let limit = self.bed_top_m + self.drop_height_m;
        let clear = self.all_top_m + 0.5 * self.gap_m;
        let bottom = match (self.block, self.lower_m) {
            (true, Some(l)) => site_bottom_m - l,
            // Nothing present (t = 0): SPEC's lattice, at its sites.
            (true, None) if self.all_top_m == f64::NEG_INFINITY => site_bottom_m,
            (true, None) => clear.min(site_bottom_m),
            (false, _) => site_bottom_m.min(limit),
        };
        if clear > bottom || bottom > limit {
            return None;
        }
        let lower = site_bottom_m - bottom;
        if self.block && self.lower_m.is_none() {
            self.lower_m = Some(lower);
        }
        self.all_top_m = self.all_top_m.max(bottom + 2.0 * self.reach_m);
        Some(lower)
    }
}

/// True when `fill` is not released whole at t = 0 (its top layer sits higher than the drop
/// height above the floor).
pub fn is_staged(plan: &ReleasePlan, fill: &LatticeFill) -> bool {
    fill.top_m - 2.0 * fill.reach_m > plan.drop_height_m
}

/// The lowest and highest points of body `i`'s capsules, m.
fn body_bottom_top_m(run: &SceneRun, i: usize) -> (f64, f64) {
    run.sim
        .body_capsules(i)
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| {
            (
                lo.min(c.a.z.min(c.b.z) - c.radius),
                hi.max(c.a.z.max(c.b.z) + c.radius),
            )
        })
}

impl SceneRun {
    /// Releases every lattice layer that may go now. Returns true once all are released.
    pub(super) fn release_lattice_layers(&mut self, fill: &LatticeFill) -> Result<bool> {
        let n_layers = fill.draws.len().div_ceil(fill.layer_len.max(1));
        if self.state.release.layers() >= n_layers {
            return Ok(true);
        }
        let t = self.sim.time_s();
        let first = self.state.release.layers() == 0;
        if !first && self.sim.steps() % RELEASE_CHECK_STEPS != 0 {
            return Ok(false);
        }
        let plan = plan(&self.cfg, &self.spec, fill);
        // The bed's top (the floor while nothing has landed) and the top of everything present.
        // A body has landed once its vertical speed is no longer that of free fall from its
        // release (a frictionless wall leaves it unchanged), it moves slower than half its
        // free-fall speed (a grazing touch in flight does not slow it that much), and it is
        // on the bed: its lowest point within a lattice gap of the bed's top at the last
        // check. Without that last part, two neighbours of the lattice that collided in flight
        // (its random speeds bring them together within milliseconds) read as landed where
        // they were: the 11,000-star study lattice read a 6.4 m bed at t = 0.025 s and let
        // its upper half go from 13 m, well past the drop height (2026-12-25, docs/dem.md).
        // The bed grows by whole bodies from the floor, one check at a time; a check is 20
        // steps, in which no bed grows by a body's height.
        let g = Vec3::new(0.0, 0.0, -self.cfg.time.gravity_m_per_s2);
        let bed_before = self.state.release.bed_top_m;
        let (mut bed_top, mut all_top) = (bed_before, f64::NEG_INFINITY);
        for i in 0..self.sim.n_bodies() {
            let (bottom, top) = body_bottom_top_m(self, i);
            all_top = all_top.max(top);
            let since = t - self.state.release.release_s[i / fill.layer_len];
            let ballistic = fill.draws[i].velocity_m_per_s + g * since;
            let v = self.sim.velocity(i);
            if (v.z - ballistic.z).abs() > LANDED_DV_M_PER_S
                && v.norm() < 0.5 * ballistic.norm()
                && bottom <= bed_before + fill.gap_m
            {
                bed_top = bed_top.max(top);
            }
        }
        self.state.release.bed_top_m = bed_top;
        // With a drop height of several spacings, layers go as a block once half the band
        // below the drop height is free: each layer released alone starts from rest and must
        // fall one spacing before the next fits, while a block of B layers falls its own height
        // in sqrt(B) times one layer's time (kinematics; not measured end to end).
        let free = bed_top + plan.drop_height_m - (all_top + 0.5 * fill.gap_m);
        if is_block(&plan, fill) && free < 0.5 * plan.drop_height_m {
            return Ok(false);
        }
        let mut round = Round::new(&plan, fill, bed_top, all_top);
        while self.state.release.layers() < n_layers {
            let k = self.state.release.layers();
            let draws =
                &fill.draws[k * fill.layer_len..((k + 1) * fill.layer_len).min(fill.draws.len())];
            let Some(lower) = round.place(draws[0].position_m.z - fill.reach_m) else {
                break;
            };
            for d in draws {
                self.sim.add_body(
                    d.template,
                    d.scale,
                    d.position_m - Vec3::new(0.0, 0.0, lower),
                    d.orientation,
                    d.velocity_m_per_s,
                    Vec3::zeros(),
                )?;
            }
            self.state.inserted += draws.len();
            self.state.release.release_s.push(t);
            self.state.release.last_lowered_m = lower;
        }
        let done = self.state.release.layers() >= n_layers;
        let staged = self.state.release.staged_layers();
        if done && staged > 0 {
            self.state.warnings.push(format!(
                "the lattice was released in stages ({} of {n_layers} layers after t = 0, each at most {:.0} mm above the bed's top): SPEC's lattice is {:.2} m tall and its top layers would hit the bed at {:.1} m/s, overlapping up to more than {:.2} dp",
                staged,
                plan.drop_height_m * 1e3,
                fill.top_m,
                plan.lattice_impact_m_per_s,
                self.cfg.compress().map_or(RELEASE_IMPACT_OVERLAP_DP_DEFAULT, |c| c
                    .release_impact_overlap_dp)
            ));
        }
        Ok(done)
    }
}

#[cfg(test)]
mod tests {
    use super::Round;

    /// The numbers of the 11,000-star study lattice (drop 6.47 m, spacing 22.5 mm, gap 7.5 mm,
    /// reach 7.5 mm), its bed 0.1 m high and everything present below 3.1 m: the free band
    /// from 3.1 m to 6.57 m holds (6.57 − 3.1)/0.0225 ≈ 154 layers. A block fills it, each
    /// layer lowered as much as the first and none above the drop height; one layer at a
    /// time, the first goes to the drop height and the next cannot follow in the same check.
    #[test]
    fn a_block_fills_the_free_band_and_a_single_release_takes_one_layer() {
        let (drop, spacing, gap, reach) = (6.47, 0.0225, 0.0075, 0.0075);
        let round = |block| Round {
            bed_top_m: 0.1,
            all_top_m: 3.1,
            drop_height_m: drop,
            gap_m: gap,
            reach_m: reach,
            block,
            lower_m: None,
        };
        let sites: Vec<f64> = (0..300).map(|k| 6.6 + spacing * k as f64).collect();
        let mut r = round(true);
        let lowered: Vec<f64> = sites.iter().map_while(|&s| r.place(s)).collect();
        assert!((150..=156).contains(&lowered.len()), "{}", lowered.len());
        let first = lowered[0];
        // The first clears what is present by half the gap: 6.6 − (3.1 + 0.00375).
        assert!((first - (6.6 - 3.10375)).abs() < 1e-12, "{first}");
        assert!(lowered.iter().all(|&l| (l - first).abs() < 1e-12));
        let top_bottom = sites[lowered.len() - 1] - first;
        assert!(top_bottom <= 0.1 + drop, "{top_bottom}");
        // A layer within the drop height is lowered to clear what is present too (were it left
        // at its site, the band below it would stay empty and the next could not go), and
        // at t = 0, with nothing present, the lattice stays at its sites.
        let mut r = round(true);
        let l = r.place(6.5).unwrap();
        assert!((l - (6.5 - 3.10375)).abs() < 1e-12, "{l}");
        let mut r = Round {
            all_top_m: f64::NEG_INFINITY,
            bed_top_m: 0.0,
            ..round(true)
        };
        assert_eq!(r.place(0.004), Some(0.0));
        assert_eq!(r.place(0.004 + spacing), Some(0.0));
        // One at a time: lowered to the drop height above the bed, and no second.
        let mut r = round(false);
        assert_eq!(r.place(6.6).map(|l| (l * 1e9).round()), Some(30.0 * 1e6));
        assert_eq!(r.place(6.6 + spacing), None);
    }
}
