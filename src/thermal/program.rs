//! Furnace programs: stages of ramps, dwells and natural cooling (SPEC §3).
//!
//! A program is a list of stages (partial debinding, full debinding + pre-sintering,
//! sintering...), each a list of segments:
//! - **ramp** at `rate_c_per_min` (> 0) to `to_c` (up or down, controlled);
//! - **dwell** for `time_min` (> 0) at the current temperature;
//! - **cool** by switching the furnace off: Newtonian cooling towards the room temperature,
//!   `T(t) = T_room + (T_0 − T_room)·exp(−t/τ)` with the furnace's time constant
//!   `time_constant_min`, until the part is taken out at `until_c` (> room).
//!
//! Profiles use °C and minutes (the furnace operator's units); [`Timeline`] works in K and s.

use crate::error::{Error, Result};
use crate::profile;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// 0 °C in kelvin.
pub const KELVIN_OFFSET: f64 = 273.15;
/// The fastest ramp accepted, °C/min: above this no furnace follows its controller.
pub const MAX_RATE_C_PER_MIN: f64 = 200.0;
/// The longest program accepted, minutes (60 days): longer is a typo.
pub const MAX_PROGRAM_MIN: f64 = 60.0 * 24.0 * 60.0;

/// What a stage does in the study's process; reports key per-stage figures on it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StageRole {
    /// Low-temperature binder removal (SPEC §3 stage 1: 230 °C, 8 h).
    PartialDebinding,
    /// Burn-out of the remaining organics and pre-sintering (stage 2: 1000 °C, 2 h).
    DebindingPresintering,
    /// Densification (stage 3: 1600 °C, 1 h).
    Sintering,
    /// Anything else (a TGA run, a test).
    Other,
}

/// One furnace segment, in profile units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Segment {
    Ramp {
        rate_c_per_min: f64,
        to_c: f64,
    },
    Dwell {
        time_min: f64,
    },
    Cool {
        time_constant_min: f64,
        until_c: f64,
    },
}

/// A named group of segments.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stage {
    pub name: String,
    pub role: StageRole,
    pub segments: Vec<Segment>,
}

/// A furnace program, validated: every segment has positive finite parameters, every ramp goes
/// somewhere, every cooling ends above room temperature and below its start.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FurnaceProgram {
    pub name: String,
    /// Where the program came from (a path or "embedded ..."), for error messages.
    #[serde(skip)]
    pub origin: String,
    /// Furnace surroundings and the natural-cooling asymptote, °C.
    pub room_temp_c: f64,
    /// The part's temperature when the program starts, °C.
    pub start_temp_c: f64,
    pub stages: Vec<Stage>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ProgramFile {
    name: String,
    #[serde(default)]
    description: Option<String>,
    room_temp_c: f64,
    #[serde(default)]
    start_temp_c: Option<f64>,
    #[serde(default)]
    stage: Vec<StageFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StageFile {
    name: String,
    #[serde(default)]
    role: Option<StageRole>,
    #[serde(default)]
    segment: Vec<SegmentFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SegmentFile {
    kind: String,
    #[serde(default)]
    rate_c_per_min: Option<f64>,
    #[serde(default)]
    to_c: Option<f64>,
    #[serde(default)]
    time_min: Option<f64>,
    #[serde(default)]
    time_constant_min: Option<f64>,
    #[serde(default)]
    until_c: Option<f64>,
}

/// The study's three-stage program with aggfab's documented ramp defaults.
pub const STUDY_PROGRAM_TOML: &str = include_str!("../../profiles/furnace/study-three-stage.toml");
/// The constant 5 °C/min TGA program of SPEC §3.
pub const TGA_PROGRAM_TOML: &str = include_str!("../../profiles/furnace/tga-5c-per-min.toml");

impl FurnaceProgram {
    /// The shipped study program (profiles/furnace/study-three-stage.toml).
    pub fn study() -> FurnaceProgram {
        Self::from_toml_str(STUDY_PROGRAM_TOML, "embedded study-three-stage.toml")
            .expect("the shipped study program is valid (tested)")
    }

    /// The shipped constant 5 °C/min TGA program (profiles/furnace/tga-5c-per-min.toml).
    pub fn tga_5c_per_min() -> FurnaceProgram {
        Self::from_toml_str(TGA_PROGRAM_TOML, "embedded tga-5c-per-min.toml")
            .expect("the shipped TGA program is valid (tested)")
    }

    /// A constant-rate ramp from room temperature to `to_c` (a TGA/dilatometer run).
    pub fn constant_ramp(rate_c_per_min: f64, to_c: f64, room_temp_c: f64) -> Result<Self> {
        let p = FurnaceProgram {
            name: format!("constant {rate_c_per_min} °C/min to {to_c} °C"),
            origin: "constant ramp".into(),
            room_temp_c,
            start_temp_c: room_temp_c,
            stages: vec![Stage {
                name: "ramp".into(),
                role: StageRole::Other,
                segments: vec![Segment::Ramp {
                    rate_c_per_min,
                    to_c,
                }],
            }],
        };
        p.validate("constant ramp")?;
        Ok(p)
    }

    /// Reads and validates a program file.
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::unreadable(path, &e))?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Parses and validates program TOML; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self> {
        // Syntax first (the loader's message), then the schema with the line of the offence.
        profile::parse_table(text, origin)?;
        let file: ProgramFile = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|r| format!(" (line {})", text[..r.start.min(text.len())].matches('\n').count() + 1))
                .unwrap_or_default();
            Error::input(
                format!("{origin}{line}"),
                e.message().to_string(),
                "check the key names, types and units against profiles/furnace/study-three-stage.toml",
            )
        })?;
        let _ = file.description;
        let mut stages = Vec::with_capacity(file.stage.len());
        for (si, st) in file.stage.into_iter().enumerate() {
            let mut segments = Vec::with_capacity(st.segment.len());
            for (gi, sg) in st.segment.into_iter().enumerate() {
                let place = format!(
                    "{origin}: stage {} '{}', segment {}",
                    si + 1,
                    st.name,
                    gi + 1
                );
                segments.push(sg.into_segment(&place)?);
            }
            stages.push(Stage {
                name: st.name,
                role: st.role.unwrap_or(StageRole::Other),
                segments,
            });
        }
        let p = FurnaceProgram {
            name: file.name,
            origin: origin.to_string(),
            room_temp_c: file.room_temp_c,
            start_temp_c: file.start_temp_c.unwrap_or(file.room_temp_c),
            stages,
        };
        p.validate(origin)?;
        Ok(p)
    }

    /// Checks the whole program; errors name the stage and segment.
    pub fn validate(&self, origin: &str) -> Result<()> {
        finite_in(
            &format!("{origin}: room_temp_c"),
            self.room_temp_c,
            -50.0,
            100.0,
            "°C",
        )?;
        finite_in(
            &format!("{origin}: start_temp_c"),
            self.start_temp_c,
            self.room_temp_c - 1e-9,
            2500.0,
            "°C (not below room_temp_c)",
        )?;
        if self.stages.is_empty() || self.stages.iter().all(|s| s.segments.is_empty()) {
            return Err(Error::input(
                origin.to_string(),
                "the program has no segments",
                "add at least one [[stage]] with a [[stage.segment]] (kind = \"ramp\", \"dwell\" or \"cool\")",
            ));
        }
        let mut temp = self.start_temp_c;
        let mut total_min = 0.0;
        for (si, st) in self.stages.iter().enumerate() {
            if st.segments.is_empty() {
                return Err(Error::input(
                    format!("{origin}: stage {} '{}'", si + 1, st.name),
                    "the stage has no segments",
                    "add a [[stage.segment]] or remove the stage",
                ));
            }
            for (gi, seg) in st.segments.iter().enumerate() {
                let place = format!(
                    "{origin}: stage {} '{}', segment {}",
                    si + 1,
                    st.name,
                    gi + 1
                );
                match *seg {
                    Segment::Ramp {
                        rate_c_per_min,
                        to_c,
                    } => {
                        positive(
                            &format!("{place} (ramp): rate_c_per_min"),
                            rate_c_per_min,
                            MAX_RATE_C_PER_MIN,
                            "°C/min",
                        )?;
                        finite_in(
                            &format!("{place} (ramp): to_c"),
                            to_c,
                            self.room_temp_c,
                            2500.0,
                            "°C (a furnace cannot ramp below room temperature)",
                        )?;
                        if (to_c - temp).abs() < 1e-9 {
                            return Err(Error::input(
                                format!("{place} (ramp): to_c"),
                                format!("the ramp starts and ends at {to_c} °C"),
                                "use a dwell to hold a temperature, or give another target",
                            ));
                        }
                        total_min += (to_c - temp).abs() / rate_c_per_min;
                        temp = to_c;
                    }
                    Segment::Dwell { time_min } => {
                        positive(
                            &format!("{place} (dwell): time_min"),
                            time_min,
                            MAX_PROGRAM_MIN,
                            "min",
                        )?;
                        total_min += time_min;
                    }
                    Segment::Cool {
                        time_constant_min,
                        until_c,
                    } => {
                        positive(
                            &format!("{place} (cool): time_constant_min"),
                            time_constant_min,
                            MAX_PROGRAM_MIN,
                            "min",
                        )?;
                        if !until_c.is_finite()
                            || until_c <= self.room_temp_c + 1e-6
                            || until_c >= temp
                        {
                            return Err(Error::input(
                                format!("{place} (cool): until_c"),
                                format!(
                                    "{until_c} °C must lie above room temperature ({} °C: natural cooling never reaches it) and below the current {temp} °C",
                                    self.room_temp_c
                                ),
                                format!(
                                    "give an unloading temperature between {} and {temp} °C, e.g. 50",
                                    self.room_temp_c
                                ),
                            ));
                        }
                        total_min += time_constant_min
                            * ((temp - self.room_temp_c) / (until_c - self.room_temp_c)).ln();
                        temp = until_c;
                    }
                }
            }
        }
        if total_min > MAX_PROGRAM_MIN {
            return Err(Error::input(
                origin.to_string(),
                format!("the program lasts {:.0} days", total_min / 1440.0),
                "keep a program under 60 days (check the units: minutes, °C/min)",
            ));
        }
        Ok(())
    }

    /// Errors if any temperature the program reaches is above the material's limit.
    pub fn check_limit(&self, origin: &str, max_temp_c: f64, limit_origin: &str) -> Result<()> {
        if self.start_temp_c > max_temp_c {
            return Err(Error::input(
                format!("{origin}: start_temp_c"),
                format!(
                    "{} °C is above the material's limit {max_temp_c} °C ({limit_origin})",
                    self.start_temp_c
                ),
                "start below the limit",
            ));
        }
        for (si, st) in self.stages.iter().enumerate() {
            for (gi, seg) in st.segments.iter().enumerate() {
                if let Segment::Ramp { to_c, .. } = seg
                    && *to_c > max_temp_c
                {
                    return Err(Error::input(
                        format!(
                            "{origin}: stage {} '{}', segment {} (ramp): to_c",
                            si + 1,
                            st.name,
                            gi + 1
                        ),
                        format!(
                            "{to_c} °C is above the material's limit {max_temp_c} °C ({limit_origin})"
                        ),
                        format!("ramp to at most {max_temp_c} °C"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The program as pieces with closed-form temperature laws.
    pub fn timeline(&self) -> Timeline {
        let room_k = self.room_temp_c + KELVIN_OFFSET;
        let mut pieces = Vec::new();
        let mut t = 0.0;
        let mut temp_k = self.start_temp_c + KELVIN_OFFSET;
        for (si, st) in self.stages.iter().enumerate() {
            for (gi, seg) in st.segments.iter().enumerate() {
                let (dur_s, law, end_k) = match *seg {
                    Segment::Ramp {
                        rate_c_per_min,
                        to_c,
                    } => {
                        let to_k = to_c + KELVIN_OFFSET;
                        let rate = (to_k - temp_k).signum() * rate_c_per_min / 60.0;
                        (
                            (to_k - temp_k) / rate,
                            TempLaw::Linear { rate_k_per_s: rate },
                            to_k,
                        )
                    }
                    Segment::Dwell { time_min } => (
                        time_min * 60.0,
                        TempLaw::Linear { rate_k_per_s: 0.0 },
                        temp_k,
                    ),
                    Segment::Cool {
                        time_constant_min,
                        until_c,
                    } => {
                        let tau = time_constant_min * 60.0;
                        let end_k = until_c + KELVIN_OFFSET;
                        (
                            tau * ((temp_k - room_k) / (end_k - room_k)).ln(),
                            TempLaw::Exponential {
                                ambient_k: room_k,
                                tau_s: tau,
                            },
                            end_k,
                        )
                    }
                };
                pieces.push(Piece {
                    stage: si,
                    segment: gi,
                    t0_s: t,
                    t1_s: t + dur_s,
                    temp0_k: temp_k,
                    law,
                });
                t += dur_s;
                temp_k = end_k;
            }
        }
        Timeline {
            pieces,
            stage_names: self.stages.iter().map(|s| s.name.clone()).collect(),
            stage_roles: self.stages.iter().map(|s| s.role).collect(),
            room_k,
        }
    }

    /// Highest temperature the program reaches, °C.
    pub fn peak_temp_c(&self) -> f64 {
        let mut peak = self.start_temp_c;
        for st in &self.stages {
            for seg in &st.segments {
                if let Segment::Ramp { to_c, .. } = seg {
                    peak = peak.max(*to_c);
                }
            }
        }
        peak
    }

    /// This program with its sintering stage (the last stage with role `sintering`) changed to
    /// peak at `peak_c` and dwell there `dwell_min`: its last ramp's target and the dwell that
    /// follows it. What the peak and dwell sweeps of docs/thermal.md vary; errors name the
    /// program and say what it lacks.
    pub fn with_sintering(&self, peak_c: f64, dwell_min: f64) -> Result<FurnaceProgram> {
        let place = format!("{}: sintering stage", self.origin);
        let st = self
            .stages
            .iter()
            .rposition(|s| s.role == StageRole::Sintering)
            .ok_or_else(|| {
                Error::input(
                    &self.origin,
                    "the program has no stage with role = \"sintering\"",
                    "give the densification stage role = \"sintering\" to vary its peak and dwell",
                )
            })?;
        let mut p = self.clone();
        let segs = &mut p.stages[st].segments;
        let ramp = segs
            .iter()
            .rposition(|s| matches!(s, Segment::Ramp { .. }))
            .ok_or_else(|| {
                Error::input(
                    &place,
                    "the sintering stage has no ramp to a peak",
                    "add a ramp segment (kind = \"ramp\") to the sintering temperature",
                )
            })?;
        if let Segment::Ramp { to_c, .. } = &mut segs[ramp] {
            *to_c = peak_c;
        }
        match segs.get_mut(ramp + 1) {
            Some(Segment::Dwell { time_min }) => *time_min = dwell_min,
            _ => segs.insert(
                ramp + 1,
                Segment::Dwell {
                    time_min: dwell_min,
                },
            ),
        }
        p.stages[st].name = format!("sintering {peak_c:.0} °C {:.2} h", dwell_min / 60.0);
        p.name = format!(
            "{} (sintering {peak_c:.0} °C, {dwell_min:.0} min)",
            self.name
        );
        p.validate(&self.origin)?;
        Ok(p)
    }
}

impl SegmentFile {
    fn into_segment(self, place: &str) -> Result<Segment> {
        let kind = self.kind.as_str();
        let allowed: &[&str] = match kind {
            "ramp" => &["rate_c_per_min", "to_c"],
            "dwell" => &["time_min"],
            "cool" => &["time_constant_min", "until_c"],
            other => {
                return Err(Error::input(
                    format!("{place}: kind"),
                    format!("unknown segment kind '{other}'"),
                    "use kind = \"ramp\", \"dwell\" or \"cool\"",
                ));
            }
        };
        let given = [
            ("rate_c_per_min", self.rate_c_per_min),
            ("to_c", self.to_c),
            ("time_min", self.time_min),
            ("time_constant_min", self.time_constant_min),
            ("until_c", self.until_c),
        ];
        for (key, v) in given {
            if v.is_some() && !allowed.contains(&key) {
                return Err(Error::input(
                    format!("{place} ({kind}): {key}"),
                    format!("a {kind} segment has no {key}"),
                    format!("a {kind} segment takes: {}", allowed.join(", ")),
                ));
            }
        }
        let need = |key: &str, v: Option<f64>| {
            v.ok_or_else(|| {
                Error::input(
                    format!("{place} ({kind}): {key}"),
                    "missing",
                    format!("a {kind} segment needs: {}", allowed.join(", ")),
                )
            })
        };
        Ok(match kind {
            "ramp" => Segment::Ramp {
                rate_c_per_min: need("rate_c_per_min", self.rate_c_per_min)?,
                to_c: need("to_c", self.to_c)?,
            },
            "dwell" => Segment::Dwell {
                time_min: need("time_min", self.time_min)?,
            },
            _ => Segment::Cool {
                time_constant_min: need("time_constant_min", self.time_constant_min)?,
                until_c: need("until_c", self.until_c)?,
            },
        })
    }
}

fn finite_in(what: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<()> {
    if !v.is_finite() {
        return Err(Error::input(
            what,
            format!("{v} is not a finite number"),
            format!("give a number in {unit}"),
        ));
    }
    if v < lo || v > hi {
        return Err(Error::input(
            what,
            format!("{v} is outside {lo}..{hi}"),
            format!("give a value in {unit} within {lo}..{hi}"),
        ));
    }
    Ok(())
}

fn positive(what: &str, v: f64, max: f64, unit: &str) -> Result<()> {
    crate::error::require_positive(what, v, unit)?;
    if v > max {
        return Err(Error::input(
            what,
            format!("{v} {unit} is above the accepted maximum {max} {unit}"),
            format!("give a value ≤ {max} {unit} (check the units)"),
        ));
    }
    Ok(())
}

/// How the temperature evolves in one piece.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TempLaw {
    /// `T = T0 + rate·(t − t0)` (a dwell has rate 0).
    Linear { rate_k_per_s: f64 },
    /// `T = T_amb + (T0 − T_amb)·exp(−(t − t0)/τ)`.
    Exponential { ambient_k: f64, tau_s: f64 },
}

/// One segment on the time axis, SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Piece {
    pub stage: usize,
    pub segment: usize,
    pub t0_s: f64,
    pub t1_s: f64,
    pub temp0_k: f64,
    pub law: TempLaw,
}

impl Piece {
    /// Temperature at `t_s` by this piece's law (valid slightly outside the piece too, which the
    /// integrator's finite differences rely on).
    pub fn temp_k(&self, t_s: f64) -> f64 {
        let dt = t_s - self.t0_s;
        match self.law {
            TempLaw::Linear { rate_k_per_s } => self.temp0_k + rate_k_per_s * dt,
            TempLaw::Exponential { ambient_k, tau_s } => {
                ambient_k + (self.temp0_k - ambient_k) * (-dt / tau_s).exp()
            }
        }
    }

    pub fn end_temp_k(&self) -> f64 {
        self.temp_k(self.t1_s)
    }
}

/// A program laid out in time.
#[derive(Clone, Debug)]
pub struct Timeline {
    pub pieces: Vec<Piece>,
    pub stage_names: Vec<String>,
    pub stage_roles: Vec<StageRole>,
    pub room_k: f64,
}

impl Timeline {
    pub fn duration_s(&self) -> f64 {
        self.pieces.last().map_or(0.0, |p| p.t1_s)
    }

    /// The piece containing `t_s` (the last one for t beyond the end).
    pub fn piece_at(&self, t_s: f64) -> &Piece {
        let i = self.pieces.partition_point(|p| p.t1_s < t_s);
        &self.pieces[i.min(self.pieces.len() - 1)]
    }

    pub fn temp_k(&self, t_s: f64) -> f64 {
        self.piece_at(t_s).temp_k(t_s)
    }

    /// End time of each stage, s.
    pub fn stage_end_s(&self) -> Vec<f64> {
        (0..self.stage_names.len())
            .map(|s| {
                self.pieces
                    .iter()
                    .filter(|p| p.stage == s)
                    .map(|p| p.t1_s)
                    .fold(0.0, f64::max)
            })
            .collect()
    }

    /// Sample times: a uniform grid of step `dt_s` plus every piece boundary, sorted, unique.
    pub fn sample_times(&self, dt_s: f64) -> Vec<f64> {
        let end = self.duration_s();
        let n = (end / dt_s).ceil() as usize;
        let mut ts: Vec<f64> = (0..=n).map(|i| (i as f64 * dt_s).min(end)).collect();
        ts.extend(self.pieces.iter().map(|p| p.t1_s));
        ts.sort_by(f64::total_cmp);
        ts.dedup_by(|a, b| (*a - *b).abs() < 1e-9 * end.max(1.0));
        ts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_programs_are_valid_and_follow_spec() {
        let p = FurnaceProgram::study();
        assert_eq!(p.stages.len(), 3);
        // SPEC §3: 230 °C 8 h, 1000 °C 2 h, 1600 °C 1 h.
        let tl = p.timeline();
        let dwell = |stage: usize, temp_c: f64, min: f64| {
            tl.pieces.iter().any(|pc| {
                pc.stage == stage
                    && matches!(pc.law, TempLaw::Linear { rate_k_per_s } if rate_k_per_s == 0.0)
                    && (pc.temp0_k - KELVIN_OFFSET - temp_c).abs() < 1e-9
                    && ((pc.t1_s - pc.t0_s) / 60.0 - min).abs() < 1e-9
            })
        };
        assert!(dwell(0, 230.0, 480.0));
        assert!(dwell(1, 1000.0, 120.0));
        assert!(dwell(2, 1600.0, 60.0));
        assert_eq!(p.peak_temp_c(), 1600.0);
        let t = FurnaceProgram::tga_5c_per_min();
        let tl = t.timeline();
        assert_eq!(tl.pieces.len(), 1);
        assert_eq!(
            tl.pieces[0].law,
            TempLaw::Linear {
                rate_k_per_s: 5.0 / 60.0
            }
        );
    }

    #[test]
    fn natural_cooling_reaches_until_c_at_its_end() {
        let p = FurnaceProgram::study();
        let tl = p.timeline();
        for pc in &tl.pieces {
            if let TempLaw::Exponential { .. } = pc.law {
                let end_c = pc.end_temp_k() - KELVIN_OFFSET;
                assert!((end_c - 50.0).abs() < 1e-9, "cooling ends at {end_c}");
            }
        }
        // continuity across pieces
        for w in tl.pieces.windows(2) {
            assert!((w[0].end_temp_k() - w[1].temp0_k).abs() < 1e-9);
            assert_eq!(w[0].t1_s, w[1].t0_s);
        }
    }

    fn err(text: &str) -> String {
        FurnaceProgram::from_toml_str(text, "p.toml")
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn bad_programs_name_the_segment() {
        let head = "name = \"x\"\nroom_temp_c = 25.0\n[[stage]]\nname = \"s\"\n";
        let e = err(&format!(
            "{head}[[stage.segment]]\nkind = \"ramp\"\nrate_c_per_min = -1.0\nto_c = 300.0\n"
        ));
        assert!(
            e.contains("segment 1 (ramp): rate_c_per_min") && e.contains("not positive"),
            "{e}"
        );
        let e = err(&format!(
            "{head}[[stage.segment]]\nkind = \"ramp\"\nrate_c_per_min = 0.0\nto_c = 300.0\n"
        ));
        assert!(e.contains("rate_c_per_min"), "{e}");
        let e = err(&format!(
            "{head}[[stage.segment]]\nkind = \"dwell\"\ntime_min = nan\n"
        ));
        assert!(e.contains("time_min") && e.contains("finite"), "{e}");
        let e = err(&format!(
            "{head}[[stage.segment]]\nkind = \"dwell\"\ntime_min = 5.0\nto_c = 3.0\n"
        ));
        assert!(e.contains("has no to_c"), "{e}");
        let e = err(&format!("{head}[[stage.segment]]\nkind = \"soak\"\n"));
        assert!(e.contains("unknown segment kind"), "{e}");
        let e = err(&format!(
            "{head}[[stage.segment]]\nkind = \"ramp\"\nrate_c_per_min = \"fast\"\nto_c = 3.0\n"
        ));
        assert!(e.contains("p.toml"), "{e}");
        let e = err("name = \"x\"\nroom_temp_c = 25.0\n");
        assert!(e.contains("no segments"), "{e}");
        let e = err(&format!(
            "{head}[[stage.segment]]\nkind = \"ramp\"\nrate_c_per_min = 5.0\nto_c = 300.0\nramp_rate = 2\n"
        ));
        assert!(e.contains("ramp_rate"), "{e}");
        let e = err(&format!(
            "{head}[[stage.segment]]\nkind = \"ramp\"\nrate_c_per_min = 5.0\nto_c = 300.0\n[[stage.segment]]\nkind = \"cool\"\ntime_constant_min = 60.0\nuntil_c = 20.0\n"
        ));
        assert!(e.contains("segment 2 (cool): until_c"), "{e}");
    }

    #[test]
    fn material_limit_is_enforced_with_the_segment_named() {
        let p = FurnaceProgram::constant_ramp(5.0, 1800.0, 25.0).unwrap();
        let e = p
            .check_limit("p.toml", 1700.0, "m.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("segment 1 (ramp): to_c") && e.contains("1700"),
            "{e}"
        );
        assert!(p.check_limit("p.toml", 1900.0, "m.toml").is_ok());
    }

    #[test]
    fn sample_grid_contains_piece_ends() {
        let tl = FurnaceProgram::study().timeline();
        let ts = tl.sample_times(600.0);
        for pc in &tl.pieces {
            assert!(ts.iter().any(|t| (t - pc.t1_s).abs() < 1e-6));
        }
        assert!(ts.windows(2).all(|w| w[1] > w[0]));
    }
}
