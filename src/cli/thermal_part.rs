//! What `aggfab thermal` and `aggfab compensate` share: the material, the program, the
//! fidelity word, and the part as the furnace sees it (a print with its region map, or a
//! uniform description).

use aggfab::geometry::{Capsule, Mesh, Vec3};
use aggfab::pipeline::Fidelity;
use aggfab::slicer::{Overrides, PrintRegions, SliceSettings};
use aggfab::thermal::from_slice::Printer;
use aggfab::thermal::{FurnaceProgram, Numerics, PartGeometry, ThermalMaterial};
use aggfab::{Error, Result};
use std::path::Path;

/// The material from `--material` or the embedded study profile.
pub fn load_material(path: Option<&Path>) -> Result<ThermalMaterial> {
    match path {
        Some(p) => ThermalMaterial::from_toml_file(p),
        None => Ok(ThermalMaterial::study()),
    }
}

/// The program from `--program` or the embedded study program.
pub fn load_program(path: Option<&Path>) -> Result<FurnaceProgram> {
    match path {
        Some(p) => FurnaceProgram::from_toml_file(p),
        None => Ok(FurnaceProgram::study()),
    }
}

/// clap parser of `--fidelity`: the preset words; the old shrinkage-model words get a pointer
/// to the flag that took them over.
pub fn parse_fidelity(s: &str) -> std::result::Result<Fidelity, String> {
    match s {
        "empirical" | "kinetic" => Err(format!(
            "'{s}' is a shrinkage model: use --shrinkage-model {s} (--fidelity now means the numerics preset, fast | standard | paper, as on every subcommand)"
        )),
        other => super::parse_arg::<Fidelity>(other),
    }
}

/// The thermal numerics of a fidelity word.
pub fn numerics(f: Fidelity) -> Numerics {
    match f {
        Fidelity::Fast => Numerics::fast(),
        Fidelity::Standard => Numerics::standard(),
        Fidelity::Paper => Numerics::paper(),
    }
}

/// The study's slicer settings, `--infill` overriding the density.
pub fn slice_settings(infill: Option<f64>) -> Result<SliceSettings> {
    SliceSettings::load(
        &[],
        &Overrides {
            infill_density: infill,
            ..Default::default()
        },
    )
}

/// A part as the furnace sees it.
pub struct DescribedPart {
    pub part: PartGeometry,
    /// The print's region map, when the part is a print (local strains); `None` for a part
    /// described by numbers (uniform strains).
    pub regions: Option<PrintRegions>,
    /// The part's mesh (part frame) and capsules, when known.
    pub mesh: Option<Mesh>,
    pub capsules: Vec<Capsule>,
    /// What was assumed, for the notes.
    pub notes: Vec<String>,
}

impl DescribedPart {
    /// A part sliced from `mesh` along `pd` with `settings`.
    pub fn sliced(
        mesh: Mesh,
        capsules: Vec<Capsule>,
        pd: Vec3,
        settings: SliceSettings,
        label: &str,
    ) -> Result<DescribedPart> {
        let print = Printer { settings, pd }.print(&mesh, label)?;
        Ok(DescribedPart {
            part: print.part,
            regions: Some(print.regions),
            mesh: Some(mesh),
            capsules,
            notes: Vec::new(),
        })
    }
}

/// The region map of an aggfab G-code, `None` (with the reason) when it has none.
pub fn gcode_regions(path: &Path) -> Result<Option<PrintRegions>> {
    let bytes = std::fs::read(path).map_err(|e| Error::unreadable(path, &e))?;
    let text = String::from_utf8_lossy(&bytes);
    PrintRegions::from_gcode(&text, &path.display().to_string()).transpose()
}

/// The part of an aggfab G-code: its walls (footer) and regions (comments). A G-code with the
/// footer but no region comments (an aggfab from before region maps) is taken as uniform, and
/// says so; one with neither (another slicer) is refused by the footer reader.
pub fn part_from_gcode(path: &Path) -> Result<DescribedPart> {
    let part = PartGeometry::from_gcode_file(path)?;
    let regions = gcode_regions(path)?;
    let mut notes = Vec::new();
    if regions.is_none() {
        notes.push(format!(
            "{}: no region comments (;AGGFAB_REGION): the part is taken as one structure at its infill weight; re-slice with this aggfab for the local prediction",
            path.display()
        ));
    }
    Ok(DescribedPart {
        part,
        regions,
        mesh: None,
        capsules: Vec::new(),
        notes,
    })
}

/// The part given by numbers: `--infill F` (and `--wall-mm`).
pub fn part_from_numbers(infill: f64, wall_mm: Option<f64>) -> Result<DescribedPart> {
    Ok(DescribedPart {
        part: PartGeometry::from_infill_and_wall(infill, wall_mm)?,
        regions: None,
        mesh: None,
        capsules: Vec::new(),
        notes: Vec::new(),
    })
}

/// The study tetrahedron (SPEC §1: 3 mm rods on a 20 mm edge), sliced with the study process
/// at `infill` (default 50 %).
pub fn study_tetrahedron(infill: Option<f64>) -> Result<DescribedPart> {
    let t = aggfab::thermal::calibration_parts::build_study_tetrahedron(infill)?;
    Ok(DescribedPart {
        part: t.print.part,
        regions: Some(t.print.regions),
        mesh: Some(t.mesh),
        capsules: t.shape.capsules,
        notes: Vec::new(),
    })
}
