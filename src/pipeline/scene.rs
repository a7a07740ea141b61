//! The scene file of `aggfab run`: the part, the process, the load, the fidelity and the goals.
//!
//! A scene is TOML (documented examples in `profiles/scenes/`); every key carries its unit and
//! unknown keys are errors. Paths inside a scene are relative to the scene file (the embedded
//! default scene's paths are relative to the repository's `profiles/` and are embedded too).

use crate::error::{Error, Result};
use crate::profile;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// What a user can ask a run to produce.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Goal {
    /// The part's watertight STL.
    Stl,
    /// G-code of the print.
    Gcode,
    /// Debinding and sintering simulation of the printed part.
    Thermal,
    /// The pre-compensated STL that sinters to nominal size.
    CompensatedStl,
    /// A DEM packing of the sintered parts.
    Packing,
    /// The strength verdict of that packing under the design load.
    Verdict,
    /// Porosity, tortuosity and lattice-Boltzmann permeability of that packing (SPEC §4b).
    Permeability,
    /// One self-contained HTML page and a JSON summary of everything above.
    Report,
}

impl Goal {
    pub const ALL: [Goal; 8] = [
        Goal::Stl,
        Goal::Gcode,
        Goal::Thermal,
        Goal::CompensatedStl,
        Goal::Packing,
        Goal::Verdict,
        Goal::Permeability,
        Goal::Report,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Goal::Stl => "stl",
            Goal::Gcode => "gcode",
            Goal::Thermal => "thermal",
            Goal::CompensatedStl => "compensated_stl",
            Goal::Packing => "packing",
            Goal::Verdict => "verdict",
            Goal::Permeability => "permeability",
            Goal::Report => "report",
        }
    }
}

impl fmt::Display for Goal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Goal {
    type Err = Error;
    fn from_str(s: &str) -> Result<Goal> {
        Goal::ALL
            .iter()
            .copied()
            .find(|g| g.name() == s)
            .ok_or_else(|| {
                Error::input(
                    "goals",
                    format!("unknown goal '{s}'"),
                    format!("use any of: {}", Goal::ALL.map(|g| g.name()).join(", ")),
                )
            })
    }
}

/// The speed/accuracy preset shared by every stage ([`crate::fidelity`]).
pub use crate::fidelity::Fidelity;

/// The part: a built-in shape with its parameters, or an STL file.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PartSection {
    /// Built-in kind (sphere, tetrapod, dolos, tetrahedron, star, cross) or `custom`.
    pub shape: Option<String>,
    /// An STL file instead of a shape (no DEM goals: the DEM needs capsules).
    pub stl: Option<PathBuf>,
    /// Custom capsule file (JSON) for `shape = "custom"`.
    pub capsules: Option<PathBuf>,
    pub ar: Option<f64>,
    pub dp_mm: Option<f64>,
    pub volume_mm3: Option<f64>,
    pub sphericity: Option<f64>,
    pub edge_mm: Option<f64>,
    /// Print direction in the part's frame (default +z).
    pub pd: Option<[f64; 3]>,
}

/// Printing: profiles and the settings a user most often changes.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PrintSection {
    pub printer: Option<PathBuf>,
    pub material: Option<PathBuf>,
    /// Infill density 0–1.
    pub infill: Option<f64>,
    pub layer_height_mm: Option<f64>,
    pub perimeters: Option<u32>,
}

/// The furnace program and the powder bed.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FurnaceSection {
    pub program: Option<PathBuf>,
    /// Partial debinding in a powder bed (SPEC §3: about a third more loss; SPEC §5: stronger).
    #[serde(default)]
    pub powder_bed: bool,
    /// Shrinkage model: "auto" (the calibration table on the program it was measured on, the
    /// master sintering curve on any other), "empirical" or "kinetic"; default: the fidelity
    /// preset's (auto for fast, kinetic for standard and paper). Scenes without the key parse
    /// as before.
    #[serde(default)]
    pub shrinkage_model: Option<crate::thermal::ShrinkageModel>,
    /// How the compensated STL is made: "predistort" (default: the inverse of the predicted
    /// displacement field, iterated) or "affine" (SPEC §3's two scale factors).
    #[serde(default)]
    pub compensation: Option<crate::thermal::compensate::CompensationMode>,
}

/// The packing simulation.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PackingSection {
    /// DEM scene profile: `pour`, `compress`, or a path.
    pub scene: Option<String>,
    /// Number of bodies (default from the fidelity preset).
    pub count: Option<usize>,
    /// Pack the pre-compensated print (sintered at nominal size) rather than the uncompensated one.
    #[serde(default = "yes")]
    pub compensated: bool,
    pub seed: Option<u64>,
    pub threads: Option<usize>,
}

fn yes() -> bool {
    true
}

impl Default for PackingSection {
    fn default() -> Self {
        PackingSection {
            scene: None,
            count: None,
            compensated: true,
            seed: None,
            threads: None,
        }
    }
}

/// The load case.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct VerdictSection {
    /// Vertical design pressure on the packing, kPa.
    pub design_load_kpa: Option<f64>,
}

/// The flow through the packing (the `permeability` goal); the cell size and tolerance come
/// from the scene's fidelity (`aggfab flow --fidelity`, docs/flow.md) unless `dx_mm` is given.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FlowSection {
    /// Section heights `[z0, z1]`, mm, in the packing's frame (default: the bed less the
    /// study's 30 mm at each end, or a quarter of a low bed).
    pub section_mm: Option<[f64; 2]>,
    /// Cell size, mm (default: the fidelity's cells per smallest capsule diameter).
    pub dx_mm: Option<f64>,
    /// Worker threads of the lattice Boltzmann solver (default: all cores).
    pub threads: Option<usize>,
}

/// A whole scene as written in the file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    pub goals: Vec<String>,
    pub fidelity: Option<String>,
    #[serde(default)]
    pub part: PartSection,
    #[serde(default)]
    pub print: PrintSection,
    #[serde(default)]
    pub furnace: FurnaceSection,
    #[serde(default)]
    pub packing: PackingSection,
    #[serde(default)]
    pub verdict: VerdictSection,
    #[serde(default)]
    pub flow: FlowSection,
}

/// A validated scene: goals parsed, paths resolved against the scene's directory.
#[derive(Clone, Debug, Serialize)]
pub struct Scene {
    /// Where the scene came from (a path, or "embedded default").
    pub origin: String,
    pub goals: Vec<Goal>,
    pub fidelity: Fidelity,
    pub part: PartSection,
    pub print: PrintSection,
    pub furnace: FurnaceSection,
    pub packing: PackingSection,
    pub verdict: VerdictSection,
    pub flow: FlowSection,
}

/// The embedded default scene: the study's printed tetrahedron through slicing, thermal
/// simulation, compensation and a fast packing verdict.
pub const DEFAULT_SCENE: &str = include_str!("../../profiles/scenes/study-tetrahedron.toml");

impl Scene {
    /// Reads and validates a scene file.
    pub fn load(path: &Path) -> Result<Scene> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::unreadable(path, &e))?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Scene::parse(&text, &path.display().to_string(), Some(&base))
    }

    /// The embedded default scene (profile paths resolve to the embedded profiles).
    pub fn default_scene() -> Scene {
        Scene::parse(DEFAULT_SCENE, "embedded default scene", None)
            .expect("the embedded scene is valid")
    }

    /// Parses scene text; `base` resolves relative paths (None: keep them as written, which the
    /// embedded profiles understand).
    pub fn parse(text: &str, origin: &str, base: Option<&Path>) -> Result<Scene> {
        let file: SceneFile = profile::from_str(text, origin)?;
        let mut goals = Vec::new();
        for g in &file.goals {
            let goal: Goal = g.parse().map_err(|_| {
                Error::input(
                    format!("{origin}: goals"),
                    format!("unknown goal '{g}'"),
                    format!("use any of: {}", Goal::ALL.map(|g| g.name()).join(", ")),
                )
            })?;
            if !goals.contains(&goal) {
                goals.push(goal);
            }
        }
        if goals.is_empty() {
            return Err(Error::input(
                format!("{origin}: goals"),
                "no goal given",
                "list what you want, e.g. goals = [\"gcode\", \"verdict\"]",
            ));
        }
        let fidelity = match &file.fidelity {
            None => Fidelity::Fast,
            Some(f) => f.parse().map_err(|_| {
                Error::input(
                    format!("{origin}: fidelity"),
                    format!("unknown fidelity '{f}'"),
                    "use fast, standard or paper",
                )
            })?,
        };
        let resolve = |p: &Option<PathBuf>| -> Option<PathBuf> {
            p.as_ref().map(|p| match base {
                Some(b) if p.is_relative() && !b.as_os_str().is_empty() => b.join(p),
                _ => p.clone(),
            })
        };
        let mut part = file.part.clone();
        part.stl = resolve(&part.stl);
        part.capsules = resolve(&part.capsules);
        let mut print = file.print.clone();
        print.printer = resolve(&print.printer);
        print.material = resolve(&print.material);
        let mut furnace = file.furnace.clone();
        furnace.program = resolve(&furnace.program);
        let mut packing = file.packing.clone();
        if let Some(s) = &packing.scene {
            if s != "pour" && s != "compress" {
                packing.scene = resolve(&Some(PathBuf::from(s))).map(|p| p.display().to_string());
            }
        }
        let scene = Scene {
            origin: origin.to_string(),
            goals,
            fidelity,
            part,
            print,
            furnace,
            packing,
            verdict: file.verdict.clone(),
            flow: file.flow.clone(),
        };
        scene.check(origin)?;
        Ok(scene)
    }

    /// Cross-field checks that single keys cannot express.
    fn check(&self, origin: &str) -> Result<()> {
        match (&self.part.shape, &self.part.stl) {
            (Some(_), Some(_)) => {
                return Err(Error::input(
                    format!("{origin}: [part]"),
                    "both `shape` and `stl` are given",
                    "give one: a built-in shape or an STL file",
                ));
            }
            (None, None) => {
                return Err(Error::input(
                    format!("{origin}: [part]"),
                    "no part given",
                    "set shape = \"tetrahedron\" (or another kind) or stl = \"part.stl\"",
                ));
            }
            _ => {}
        }
        if self.part.stl.is_some() {
            let shape_keys = [
                self.part.ar,
                self.part.dp_mm,
                self.part.volume_mm3,
                self.part.sphericity,
                self.part.edge_mm,
            ];
            if shape_keys.iter().any(Option::is_some) || self.part.capsules.is_some() {
                return Err(Error::input(
                    format!("{origin}: [part]"),
                    "shape parameters are given with an STL part",
                    "drop ar/dp_mm/volume_mm3/sphericity/edge_mm/capsules, or use `shape`",
                ));
            }
            if let Some(g) = self
                .goals
                .iter()
                .find(|g| matches!(g, Goal::Packing | Goal::Verdict | Goal::Permeability))
            {
                return Err(Error::input(
                    format!("{origin}: goals"),
                    format!("goal '{g}' needs the part as capsules, but the part is an STL file"),
                    "use a built-in or custom capsule shape for packing/verdict goals",
                ));
            }
        }
        if let Some(shape) = &self.part.shape {
            let kind: crate::geometry::ShapeKind = shape.parse().map_err(|_| {
                Error::input(
                    format!("{origin}: [part] shape"),
                    format!("unknown shape '{shape}'"),
                    "use sphere, tetrapod, dolos, tetrahedron, star, cross or custom",
                )
            })?;
            if (kind == crate::geometry::ShapeKind::Custom) != self.part.capsules.is_some() {
                return Err(Error::input(
                    format!("{origin}: [part]"),
                    "`capsules` goes with shape = \"custom\" and only with it",
                    "set both or neither",
                ));
            }
        }
        if let Some(i) = self.print.infill {
            if !(0.0..=1.0).contains(&i) || !i.is_finite() {
                return Err(Error::input(
                    format!("{origin}: [print] infill"),
                    format!("{i} is outside 0–1"),
                    "give the infill density as a fraction, e.g. 0.5",
                ));
            }
        }
        if let Some(h) = self.print.layer_height_mm {
            crate::error::require_positive(&format!("{origin}: [print] layer_height_mm"), h, "mm")?;
        }
        if let Some(p) = self.verdict.design_load_kpa {
            crate::error::require_positive(
                &format!("{origin}: [verdict] design_load_kpa"),
                p,
                "kPa",
            )?;
        }
        if self.goals.contains(&Goal::Verdict) && self.verdict.design_load_kpa.is_none() {
            return Err(Error::input(
                format!("{origin}: [verdict] design_load_kpa"),
                "the verdict goal needs a design load",
                "set design_load_kpa, e.g. 500",
            ));
        }
        if let Some(d) = self.flow.dx_mm {
            crate::error::require_positive(&format!("{origin}: [flow] dx_mm"), d, "mm")?;
        }
        if let Some([z0, z1]) = self.flow.section_mm {
            if !(z0.is_finite() && z1.is_finite() && z0 < z1) {
                return Err(Error::input(
                    format!("{origin}: [flow] section_mm"),
                    format!("[{z0}, {z1}] is not an increasing pair of heights"),
                    "give [z0, z1] in mm with z0 < z1, e.g. [30.0, 90.0]",
                ));
            }
        }
        if let Some(0) = self.flow.threads {
            return Err(Error::input(
                format!("{origin}: [flow] threads"),
                "0 threads",
                "give at least 1, or leave it out for all cores",
            ));
        }
        if let Some(0) = self.packing.count {
            return Err(Error::input(
                format!("{origin}: [packing] count"),
                "0 bodies",
                "give at least 1",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_default_scene_is_valid_and_asks_for_the_study_chain() {
        let s = Scene::default_scene();
        assert_eq!(s.part.shape.as_deref(), Some("tetrahedron"));
        for g in [
            Goal::Gcode,
            Goal::Thermal,
            Goal::CompensatedStl,
            Goal::Verdict,
            Goal::Permeability,
        ] {
            assert!(s.goals.contains(&g), "{g}");
        }
        assert_eq!(s.fidelity, Fidelity::Fast);
    }

    #[test]
    fn invalid_scenes_name_the_key() {
        let bad = [
            (
                "goals = [\"gcode\", \"teleport\"]\n[part]\nshape = \"tetrahedron\"\n",
                "teleport",
            ),
            (
                "goals = [\"gcode\"]\n[part]\nshape = \"tetrahedron\"\nstl = \"a.stl\"\n",
                "both",
            ),
            (
                "goals = [\"verdict\"]\n[part]\nstl = \"a.stl\"\n[verdict]\ndesign_load_kpa = 5\n",
                "capsules",
            ),
            (
                "goals = [\"gcode\"]\n[part]\nshape = \"tetrahedron\"\n[print]\ninfill = 1.5\n",
                "infill",
            ),
            (
                "goals = [\"gcode\"]\n[part]\nshape = \"tetrahedron\"\n[print]\nlayer_height_mm = -0.5\n",
                "layer_height_mm",
            ),
            (
                "goals = [\"gcode\"]\n[part]\nshape = \"tetrahedron\"\ncolour = \"red\"\n",
                "colour",
            ),
            (
                "goals = [\"verdict\"]\n[part]\nshape = \"tetrahedron\"\n",
                "design_load_kpa",
            ),
            ("goals = []\n[part]\nshape = \"tetrahedron\"\n", "goal"),
            (
                "goals = [\"permeability\"]\n[part]\nshape = \"tetrahedron\"\n[flow]\ndx_mm = 0\n",
                "[flow] dx_mm",
            ),
            (
                "goals = [\"permeability\"]\n[part]\nshape = \"tetrahedron\"\n[flow]\nsection_mm = [40.0, 10.0]\n",
                "[flow] section_mm",
            ),
            (
                "goals = [\"gcode\"]\nfidelity = \"ultra\"\n[part]\nshape = \"tetrahedron\"\n",
                "fidelity",
            ),
            ("goals = [\"gcode\"]\n[part]\nshape = \"blob\"\n", "blob"),
            (
                "goals = [\"gcode\"]\n[part]\nshape = \"tetrahedron\"\ndp_mm = \"three\"\n",
                "dp_mm",
            ),
        ];
        for (text, needle) in bad {
            let e = Scene::parse(text, "s.toml", None).unwrap_err();
            let msg = e.to_string();
            assert_eq!(e.exit_code(), 2);
            assert!(
                msg.contains("s.toml") && msg.contains(needle),
                "{needle}: {msg}"
            );
        }
    }
}
