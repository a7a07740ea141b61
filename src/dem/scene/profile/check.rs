//! Range checks of a [`SceneConfig`]: every value a caller may have changed, each error naming
//! the key and the fix (the enums already rule out the either/or mistakes).

use super::*;
use crate::error::{Bounds, Result, require_in};

impl SceneConfig {
    /// Checks every value; errors name the key and the fix. (The enums already rule out the
    /// either/or mistakes; this checks the ranges, which a caller may have changed.)
    pub fn validate(&self, origin: &str) -> Result<()> {
        use Bounds::*;
        let check = |key: &str, v: f64, b: Bounds, unit: &str| {
            require_in(&format!("{origin}: {key}"), v, b, unit, "").map(|_| ())
        };
        check(
            "[particles] density_kg_per_m3",
            self.particles.density_kg_per_m3,
            Positive,
            "kg/m³",
        )?;
        check(
            "[particles] polydispersity",
            self.particles.polydispersity,
            ClosedOpen(0.0, 0.5),
            "",
        )?;
        if let Some(d) = self.particles.dp_mm {
            check("[particles] dp_mm", d, Positive, "mm")?;
        }
        if let Damping::Restitution(e) = self.contact.damping {
            check("[contact] restitution", e, OpenClosed(0.0, 1.0), "")?;
            // The floored (no-pull) dashpot cannot bounce less than at ηn = 0.999, the
            // largest damping accepted: a lower restitution would silently become that one.
            let e_min = restitution_clamped(ETA_N_MAX);
            if e < e_min {
                return Err(Error::input(
                    format!("{origin}: [contact] restitution"),
                    format!(
                        "{e} is below {e_min:.4}, the least restitution of the contact law (a dashpot that never pulls, at the largest damping eta_n = {ETA_N_MAX})"
                    ),
                    format!("give restitution >= {:.4}", (e_min * 1e4).ceil() / 1e4),
                ));
            }
        }
        self.law().validate(origin)?;
        match self.container.diameter {
            ContainerDiameter::Mm(d) => check("[container] diameter_mm", d, Positive, "mm")?,
            ContainerDiameter::ParticleLengths(f) => {
                check("[container] diameter_particle_lengths", f, Positive, "")?
            }
        }
        if let Some(h) = self.container.height_mm {
            check("[container] height_mm", h, Positive, "mm")?;
        }
        let t = &self.time;
        if let Some(dt) = t.dt_s {
            check("[time] dt_s", dt, Positive, "s")?;
        }
        require_in(
            &format!("{origin}: [time] tcol_steps"),
            t.tcol_steps,
            AtLeast(1.0),
            "",
            "SPEC: 20",
        )?;
        check(
            "[time] gravity_m_per_s2",
            t.gravity_m_per_s2,
            NonNegative,
            "m/s²",
        )?;
        check(
            "[time] skin_per_dp",
            t.skin_per_dp,
            OpenClosed(0.0, 2.0),
            "",
        )?;
        check(
            "[output] core_trim_mm",
            self.output.core_trim_mm,
            NonNegative,
            "mm",
        )?;
        check(
            "[output] vtk_frame_interval_s",
            self.output.vtk_frame_interval_s,
            Positive,
            "s",
        )?;
        match &self.protocol {
            Protocol::Pour(p) => {
                check(
                    "[pour] insertion_height_mm",
                    p.insertion_height_mm,
                    Positive,
                    "mm",
                )?;
                check(
                    "[pour] batch_grid",
                    p.batch_grid as f64,
                    Closed(1.0, 100.0),
                    "",
                )?;
                check("[pour] batch_interval_s", p.batch_interval_s, Positive, "s")?;
                check(
                    "[pour] horizontal_speed_max_m_per_s",
                    p.horizontal_speed_max_m_per_s,
                    NonNegative,
                    "m/s",
                )?;
                check("[pour] settle_min_s", p.settle_min_s, NonNegative, "s")?;
                check(
                    "[pour] settle_max_s",
                    p.settle_max_s,
                    AtLeast(p.settle_min_s.max(f64::MIN_POSITIVE)),
                    "s",
                )?;
                check(
                    "[pour] settle_ke_per_body_j",
                    p.settle_ke_per_body_j,
                    NonNegative,
                    "J",
                )?;
                match self.container.height_mm {
                    None => {
                        return Err(Error::input(
                            format!("{origin}: [container] height_mm"),
                            "missing for a pour scene",
                            "give the cylinder height, mm (SPEC: 700)",
                        ));
                    }
                    Some(h) if h <= p.insertion_height_mm => {
                        return Err(Error::input(
                            format!("{origin}: [pour] insertion_height_mm"),
                            format!(
                                "{} mm is not below [container] height_mm = {h} mm",
                                p.insertion_height_mm
                            ),
                            "insert below the top of the cylinder",
                        ));
                    }
                    _ => {}
                }
            }
            Protocol::Compress(c) => {
                check(
                    "[compress] lattice_gap_dp",
                    c.lattice_gap_dp,
                    NonNegative,
                    "dp",
                )?;
                check(
                    "[compress] speed_max_m_per_s",
                    c.speed_max_m_per_s,
                    NonNegative,
                    "m/s",
                )?;
                check(
                    "[compress] settle_time_factor",
                    c.settle_time_factor,
                    NonNegative,
                    "",
                )?;
                check(
                    "[compress] piston_speed_m_per_s",
                    c.piston_speed_m_per_s,
                    Positive,
                    "m/s",
                )?;
                check("[compress] target_force_n", c.target_force_n, Positive, "N")?;
                check("[compress] hold_s", c.hold_s, NonNegative, "s")?;
                check(
                    "[compress] overlap_limit_dp",
                    c.overlap_limit_dp,
                    Positive,
                    "dp",
                )?;
                check(
                    "[compress] release_impact_overlap_dp",
                    c.release_impact_overlap_dp,
                    Positive,
                    "dp",
                )?;
                check(
                    "[compress] rest_unbalanced_force",
                    c.rest_unbalanced_force,
                    OpenClosed(0.0, 1.0),
                    "",
                )?;
                check(
                    "[compress] hold_max_s",
                    c.hold_max_s,
                    AtLeast(c.hold_s),
                    "s",
                )?;
            }
        }
        if let Some(l) = &self.load {
            check("[load] pressure_kpa", l.pressure_kpa, Positive, "kPa")?;
            check(
                "[load] overlap_dp",
                l.overlap_dp,
                OpenClosed(0.0, 0.05),
                "dp",
            )?;
            check(
                "[load] piston_speed_m_per_s",
                l.piston_speed_m_per_s,
                Positive,
                "m/s",
            )?;
            check(
                "[load] rest_unbalanced_force",
                l.rest_unbalanced_force,
                OpenClosed(0.0, 1.0),
                "",
            )?;
            check("[load] hold_max_s", l.hold_max_s, Positive, "s")?;
        }
        let sl = &self.sleep;
        check("[sleep] speed_m_per_s", sl.speed_m_per_s, Positive, "m/s")?;
        check(
            "[sleep] force_ratio",
            sl.force_ratio,
            OpenClosed(0.0, 1.0),
            "",
        )?;
        check("[sleep] quiet_s", sl.quiet_s, Positive, "s")?;
        check("[sleep] wake_factor", sl.wake_factor, AtLeast(1.0), "")?;
        Ok(())
    }
}
