//! Which part of the bed the flow is computed in: a cylinder cut between two heights (the
//! study's set-up), or a box whose four side faces are walls.

use super::bed::Bed;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// The study ignored the top and bottom 30 mm of each bed (wall and free-surface effects,
/// SPEC §4b): the default section is the bed less this at both ends.
pub const STUDY_TRIM_MM: f64 = 30.0;

/// What the user asked for, mm in the packing's coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum SectionRequest {
    /// The bed less [`STUDY_TRIM_MM`] at top and bottom (a quarter of the bed each where the
    /// bed is lower than three times that).
    Default,
    /// The container's cylinder between two heights.
    Cylinder { z0_mm: f64, z1_mm: f64 },
    /// A box; its four side faces are walls.
    Box {
        x_mm: [f64; 2],
        y_mm: [f64; 2],
        z_mm: [f64; 2],
    },
}

/// A resolved section, m.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Section {
    pub z_lo_m: f64,
    pub z_hi_m: f64,
    /// `None`: the container's whole cross-section; `Some`: a box `[x0, x1, y0, y1]`, m.
    pub box_xy_m: Option<[f64; 4]>,
    /// Container radius, m.
    pub radius_m: f64,
}

impl Section {
    /// Cross-section area, m² (the container's disc or the box's rectangle).
    pub fn area_m2(&self) -> f64 {
        match self.box_xy_m {
            None => std::f64::consts::PI * self.radius_m * self.radius_m,
            Some([x0, x1, y0, y1]) => (x1 - x0) * (y1 - y0),
        }
    }

    pub fn height_m(&self) -> f64 {
        self.z_hi_m - self.z_lo_m
    }

    /// Whether a point is inside the section's cross-section (x, y).
    #[inline]
    pub fn inside_xy(&self, x: f64, y: f64) -> bool {
        match self.box_xy_m {
            None => x * x + y * y < self.radius_m * self.radius_m,
            Some([x0, x1, y0, y1]) => x > x0 && x < x1 && y > y0 && y < y1,
        }
    }

    /// Width of the cross-section, m (the container's diameter or the box's smaller side).
    pub fn width_m(&self) -> f64 {
        match self.box_xy_m {
            None => 2.0 * self.radius_m,
            Some([x0, x1, y0, y1]) => (x1 - x0).min(y1 - y0),
        }
    }

    /// "cylinder z 30.0–124.1 mm" or "box x … y … z … mm", for reports.
    pub fn describe(&self) -> String {
        let mm = |v: f64| v * 1e3;
        match self.box_xy_m {
            None => format!(
                "cylinder r {:.1} mm, z {:.1}–{:.1} mm",
                mm(self.radius_m),
                mm(self.z_lo_m),
                mm(self.z_hi_m)
            ),
            Some([x0, x1, y0, y1]) => format!(
                "box x {:.1}–{:.1}, y {:.1}–{:.1}, z {:.1}–{:.1} mm",
                mm(x0),
                mm(x1),
                mm(y0),
                mm(y1),
                mm(self.z_lo_m),
                mm(self.z_hi_m)
            ),
        }
    }
}

/// Resolves a request against a bed; refuses sections that are not inside the bed. Returns the
/// section and a note when the default had to shrink its trim for a low bed.
pub fn resolve(req: &SectionRequest, bed: &Bed) -> Result<(Section, Option<String>)> {
    let (floor, top) = (bed.floor_z_m, bed.top_z_m);
    let bed_mm = format!("{:.1}–{:.1} mm", floor * 1e3, top * 1e3);
    let check_z = |flag: &str, z0: f64, z1: f64| -> Result<()> {
        if !(z0.is_finite() && z1.is_finite()) || z1 <= z0 {
            return Err(Error::input(
                flag,
                format!(
                    "heights {:.3}, {:.3} mm are not an increasing pair",
                    z0 * 1e3,
                    z1 * 1e3
                ),
                "give Z0,Z1 with Z0 < Z1, in mm",
            ));
        }
        if z0 < floor - 1e-9 || z1 > top + 1e-9 {
            return Err(Error::input(
                flag,
                format!(
                    "z {:.1}–{:.1} mm is outside the bed, which fills z {bed_mm}",
                    z0 * 1e3,
                    z1 * 1e3
                ),
                format!(
                    "give heights between {:.1} and {:.1} mm",
                    floor * 1e3,
                    top * 1e3
                ),
            ));
        }
        Ok(())
    };
    match *req {
        SectionRequest::Default => {
            let h = top - floor;
            let study = STUDY_TRIM_MM * 1e-3;
            let (trim, note) = if h >= 3.0 * study {
                (study, None)
            } else {
                (
                    h / 4.0,
                    Some(format!(
                        "the bed ({:.1} mm) is lower than 3 × the study's {STUDY_TRIM_MM} mm trim: the default section trims a quarter of it at each end",
                        h * 1e3
                    )),
                )
            };
            Ok((
                Section {
                    z_lo_m: floor + trim,
                    z_hi_m: top - trim,
                    box_xy_m: None,
                    radius_m: bed.radius_m,
                },
                note,
            ))
        }
        SectionRequest::Cylinder { z0_mm, z1_mm } => {
            let (z0, z1) = (z0_mm * 1e-3, z1_mm * 1e-3);
            check_z("--section-mm", z0, z1)?;
            Ok((
                Section {
                    z_lo_m: z0,
                    z_hi_m: z1,
                    box_xy_m: None,
                    radius_m: bed.radius_m,
                },
                None,
            ))
        }
        SectionRequest::Box { x_mm, y_mm, z_mm } => {
            let v = [x_mm[0], x_mm[1], y_mm[0], y_mm[1]].map(|v| v * 1e-3);
            if !v.iter().all(|x| x.is_finite()) || v[1] <= v[0] || v[3] <= v[2] {
                return Err(Error::input(
                    "--box-mm",
                    format!("x {:?} / y {:?} mm are not increasing pairs", x_mm, y_mm),
                    "give X0,X1,Y0,Y1,Z0,Z1 with each pair increasing, in mm",
                ));
            }
            let (z0, z1) = (z_mm[0] * 1e-3, z_mm[1] * 1e-3);
            check_z("--box-mm", z0, z1)?;
            let r = bed.radius_m;
            let corner_out = [(v[0], v[2]), (v[0], v[3]), (v[1], v[2]), (v[1], v[3])]
                .iter()
                .any(|(x, y)| x * x + y * y > r * r);
            if corner_out {
                return Err(Error::input(
                    "--box-mm",
                    format!(
                        "the box's corners reach outside the container (radius {:.1} mm about x = y = 0): the box is outside the bed",
                        r * 1e3
                    ),
                    format!(
                        "keep every corner within {:.1} mm of the axis, e.g. --box-mm -{h:.0},{h:.0},-{h:.0},{h:.0},Z0,Z1",
                        r * 1e3,
                        h = (r * 1e3 / 2f64.sqrt()).floor()
                    ),
                ));
            }
            Ok((
                Section {
                    z_lo_m: z0,
                    z_hi_m: z1,
                    box_xy_m: Some(v),
                    radius_m: r,
                },
                None,
            ))
        }
    }
}
