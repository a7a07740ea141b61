//! The result of a DEM run as plain data: bodies, container, contacts, run figures.
//! SI units, names carry them. Serialisable (serde) for the analysis stage and `--output`.

use super::body::BodyTemplate;
use super::rotation::Quat;
use super::sim::Features;
use super::{Sim, Vec3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// One contact: between two bodies (`body_j`) or a body and a wall (`wall`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactRecord {
    pub body_i: u32,
    pub body_j: Option<u32>,
    /// Wall id: 0 floor, 1 cylinder, 2 piston (see [`Container`]).
    pub wall: Option<u32>,
    /// Contact point, m.
    pub point_m: Vec3,
    /// Unit normal from body i towards body j (or from the wall into body i for walls).
    pub normal: Vec3,
    /// Normal force magnitude, N (≥ 0).
    pub fn_n: f64,
    /// Tangential force vector on body j (on body i for walls), N.
    pub ft_n: Vec3,
    /// Overlap, m.
    pub overlap_m: f64,
}

/// A capsule in world coordinates, m.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldCapsule {
    pub a_m: Vec3,
    pub b_m: Vec3,
    pub radius_m: f64,
}

/// A body in the final state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BodyRecord {
    pub template: u32,
    /// Size relative to the template.
    pub scale: f64,
    /// Centre of mass, m.
    pub position_m: Vec3,
    /// Body (principal) frame → world.
    pub orientation: Quat,
    /// Velocity, m/s.
    pub velocity_m_per_s: Vec3,
    pub angular_velocity_rad_per_s: Vec3,
    pub mass_kg: f64,
    pub volume_m3: f64,
    pub capsules: Vec<WorldCapsule>,
}

/// The container: a cylinder of `radius_m` on a floor at `floor_z_m`, with a piston for the
/// compression scene. Wall ids of [`ContactRecord::wall`]: 0 floor, 1 cylinder, 2 piston.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Container {
    pub radius_m: f64,
    pub floor_z_m: f64,
    pub height_m: f64,
    pub piston_z_m: Option<f64>,
    /// Force the packing exerts on the piston (upwards positive), N.
    pub piston_force_n: Option<f64>,
    /// Force the packing exerts on the floor (downwards positive), N.
    pub floor_force_n: f64,
}

/// Run figures.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunStats {
    pub bodies: usize,
    pub capsules: usize,
    pub steps: u64,
    pub simulated_s: f64,
    pub wall_s: f64,
    pub body_steps_per_s: f64,
    pub capsule_steps_per_s: f64,
    pub threads: usize,
    pub seed: u64,
    pub dt_s: f64,
    pub tcol_s: f64,
    pub dt_stable_max_s: f64,
    pub integrator: String,
    pub fidelity: String,
    pub restitution_spec: f64,
    pub restitution_effective: f64,
    /// Porosity of the whole bed, floor to top (SPEC §4).
    pub porosity: f64,
    /// Porosity of the bed less `[output] core_trim_mm` (SPEC: 30 mm) at the bottom and the
    /// top (the cylinder wall stays in). Not the analysis' `porosity_interior`, which also keeps
    /// one particle length off the cylinder wall.
    #[serde(alias = "porosity_core")]
    pub porosity_trimmed: f64,
    /// Top of the packing above the floor, m (the piston for the compression scene).
    pub bed_height_m: f64,
    /// Largest overlap / smaller capsule diameter in the final state.
    pub max_overlap_dp: f64,
    /// The same over the whole run.
    pub max_overlap_dp_run: f64,
    pub kinetic_energy_j: f64,
    pub kinetic_energy_per_body_j: f64,
    pub contacts: usize,
    pub wall_contacts: usize,
    /// Mean particle–particle contacts per body (physical contacts: one per touch).
    pub coordination: f64,
    pub neighbor_builds: u64,
    /// Listed capsule pairs summed over the steps of this process's part of the run (a resume
    /// counts from itself; 0: not counted, e.g. a packing read back from another engine).
    #[serde(default)]
    pub pair_steps_listed: u64,
    /// Of those, the evaluations skipped because the pair was apart by more than its two
    /// bodies had travelled since (the same results as evaluating them).
    #[serde(default)]
    pub pair_steps_skipped: u64,
    pub settled: bool,
    pub stop_reason: String,
    pub features: Option<Features>,
    pub memory_bytes: usize,
    pub memory_bytes_per_body: f64,
    pub warnings: Vec<String>,
    /// Where the run's steps and wall time went, phase by phase (empty for a packing read
    /// back from another engine or written before this was recorded).
    #[serde(default)]
    pub phases: Vec<PhaseStats>,
}

/// A run's counters: cumulative where a phase ended (the scene's marks) or over one phase
/// ([`PhaseStats`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PhaseCounts {
    pub steps: u64,
    pub simulated_s: f64,
    /// Wall time, s (across resumes).
    pub wall_s: f64,
    /// Body-steps done.
    pub body_steps: u64,
    /// Of those, the body-steps of sleeping bodies (0 with sleeping off).
    pub asleep_body_steps: u64,
    pub neighbor_builds: u64,
    /// Time step at the end, s (a piston's stiffening lowers it).
    pub dt_s: f64,
}

impl PhaseCounts {
    /// What was done between `before` and these counters (the step is these counters').
    pub fn since(&self, before: &PhaseCounts) -> PhaseCounts {
        PhaseCounts {
            steps: self.steps - before.steps,
            simulated_s: self.simulated_s - before.simulated_s,
            wall_s: self.wall_s - before.wall_s,
            body_steps: self.body_steps - before.body_steps,
            asleep_body_steps: self.asleep_body_steps - before.asleep_body_steps,
            neighbor_builds: self.neighbor_builds - before.neighbor_builds,
            dt_s: self.dt_s,
        }
    }
}

/// One phase of a scene run (insertion, settle, piston approach, piston hold): what it cost.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PhaseStats {
    /// The phase's word, as in messages ("insertion", "settle", "piston approach", ...).
    pub phase: String,
    #[serde(flatten)]
    pub counts: PhaseCounts,
}

impl PhaseStats {
    /// One line for a report: each phase's wall time, steps and, where bodies slept, the
    /// share of its body-steps asleep (empty when nothing was recorded).
    pub fn summary(phases: &[PhaseStats]) -> String {
        phases
            .iter()
            .map(|p| {
                let c = &p.counts;
                let asleep = if c.asleep_body_steps > 0 {
                    format!(
                        ", {:.0} % asleep",
                        100.0 * c.asleep_body_steps as f64 / c.body_steps.max(1) as f64
                    )
                } else {
                    String::new()
                };
                format!(
                    "{} {:.1} s ({} steps of {:.2e} s{asleep})",
                    p.phase, c.wall_s, c.steps, c.dt_s
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// What a run reports besides the packing's geometry (the inputs of [`Packing::assemble`]).
#[derive(Clone, Debug, Default)]
pub struct RunFigures {
    pub steps: u64,
    pub simulated_s: f64,
    pub wall_s: f64,
    /// Body-steps done (for the throughput).
    pub body_steps: u64,
    /// Capsule-steps done (0: not counted).
    pub capsule_steps: u64,
    pub threads: usize,
    pub seed: u64,
    pub dt_s: f64,
    pub tcol_s: f64,
    pub dt_stable_max_s: f64,
    pub integrator: String,
    pub fidelity: String,
    pub kinetic_energy_j: f64,
    /// Largest overlap / dp over the run (`None`: only the final state is known).
    pub max_overlap_dp_run: Option<f64>,
    pub neighbor_builds: u64,
    /// See [`RunStats::pair_steps_listed`] (0: not counted).
    pub pair_steps_listed: u64,
    /// See [`RunStats::pair_steps_skipped`].
    pub pair_steps_skipped: u64,
    pub settled: bool,
    pub stop_reason: String,
    pub features: Option<Features>,
    pub memory_bytes: usize,
    pub warnings: Vec<String>,
    /// Per-phase figures (empty: not recorded).
    pub phases: Vec<PhaseStats>,
}

/// A finished packing.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Packing {
    pub templates: Vec<BodyTemplate>,
    pub bodies: Vec<BodyRecord>,
    pub container: Container,
    pub contacts: Vec<ContactRecord>,
    pub stats: RunStats,
    /// The scene as run (after profile, flags and fidelity).
    pub scene: super::SceneConfig,
}

impl Packing {
    /// The packing of a finished run (aggfab's DEM or a LAMMPS run read back): porosities
    /// (whole bed from the floor to `top_m`, and trimmed by `[output] core_trim_mm`), contact
    /// counts, coordination, overlaps and the warnings every packing must carry (an overlap
    /// above the compression scene's limit, a bed too low for the trimmed porosity).
    pub fn assemble(
        templates: Vec<BodyTemplate>,
        bodies: Vec<BodyRecord>,
        contacts: Vec<ContactRecord>,
        container: Container,
        scene: super::SceneConfig,
        top_m: f64,
        run: RunFigures,
    ) -> Packing {
        let trim = scene.output.core_trim_mm * 1e-3;
        let (porosity, porosity_trimmed) =
            bed_porosities(&templates, &bodies, &container, &scene, top_m);
        let n = bodies.len();
        let pair_contacts = contacts.iter().filter(|c| c.body_j.is_some()).count();
        let wall_contacts = contacts.len() - pair_contacts;
        let dp_of = |b: usize| {
            2.0 * bodies[b]
                .capsules
                .iter()
                .map(|k| k.radius_m)
                .fold(f64::INFINITY, f64::min)
        };
        let max_overlap = contacts
            .iter()
            .map(|c| {
                let d = dp_of(c.body_i as usize)
                    .min(c.body_j.map_or(f64::INFINITY, |j| dp_of(j as usize)));
                c.overlap_m / d
            })
            .fold(0.0, f64::max);
        let max_overlap_run = run
            .max_overlap_dp_run
            .unwrap_or(max_overlap)
            .max(max_overlap);
        let mut warnings = run.warnings;
        if let Some(c) = scene.compress() {
            if max_overlap_run > c.overlap_limit_dp {
                warnings.push(format!(
                    "the largest overlap during the run was {max_overlap_run:.3} dp, above the {:.3} dp SPEC §4 allows: lower dt_s or raise kn",
                    c.overlap_limit_dp
                ));
            }
        }
        if !scene.contact.merge {
            warnings.push(
                "[contact] merge = false: every capsule contact was its own spring (as LAMMPS's glued spheres have them), so a touch at a joint or along a rod counted several times in the forces, k and the coordination: a comparison run, not SPEC's model (issue 12)"
                    .to_string(),
            );
        }
        if !porosity_trimmed.is_finite() {
            warnings.push(format!(
                "the packing is lower than twice core_trim_mm ({:.0} mm): porosity_trimmed is undefined (reported as 0)",
                2.0 * trim * 1e3
            ));
        }
        let wall_s = run.wall_s.max(1e-9);
        let law = scene.law();
        let stats = RunStats {
            bodies: n,
            capsules: bodies.iter().map(|b| b.capsules.len()).sum(),
            steps: run.steps,
            simulated_s: run.simulated_s,
            wall_s: run.wall_s,
            body_steps_per_s: run.body_steps as f64 / wall_s,
            capsule_steps_per_s: run.capsule_steps as f64 / wall_s,
            threads: run.threads,
            seed: run.seed,
            dt_s: run.dt_s,
            tcol_s: run.tcol_s,
            dt_stable_max_s: run.dt_stable_max_s,
            integrator: run.integrator,
            fidelity: run.fidelity,
            restitution_spec: law.restitution_spec(),
            restitution_effective: law.restitution_effective(),
            porosity,
            porosity_trimmed: if porosity_trimmed.is_finite() {
                porosity_trimmed
            } else {
                0.0
            },
            bed_height_m: top_m,
            max_overlap_dp: max_overlap,
            max_overlap_dp_run: max_overlap_run,
            kinetic_energy_j: run.kinetic_energy_j,
            kinetic_energy_per_body_j: run.kinetic_energy_j / n.max(1) as f64,
            contacts: pair_contacts,
            wall_contacts,
            coordination: 2.0 * pair_contacts as f64 / n.max(1) as f64,
            neighbor_builds: run.neighbor_builds,
            pair_steps_listed: run.pair_steps_listed,
            pair_steps_skipped: run.pair_steps_skipped,
            settled: run.settled,
            stop_reason: run.stop_reason,
            features: run.features,
            memory_bytes: run.memory_bytes,
            memory_bytes_per_body: run.memory_bytes as f64 / n.max(1) as f64,
            warnings,
            phases: run.phases,
        };
        Packing {
            templates,
            bodies,
            container,
            contacts,
            stats,
            scene,
        }
    }

    /// The same packing with every body drawn as its template in `templates` (same index) at
    /// its final pose and scale: world capsules, volume, mass and the porosities recomputed
    /// (bed height, contacts and run figures kept). For a run of stand-in bodies (glued
    /// spheres in the capsule union's body frame, with the union's mass properties) whose
    /// porosity must be that of the true bodies, as the LAMMPS importer rebuilds them.
    pub fn redrawn(mut self, templates: Vec<BodyTemplate>) -> Packing {
        for b in &mut self.bodies {
            let t = &templates[b.template as usize];
            let r = b.orientation.matrix();
            let s = b.scale;
            b.capsules = t
                .capsules
                .iter()
                .map(|c| WorldCapsule {
                    a_m: b.position_m + r * (c.a_m * s),
                    b_m: b.position_m + r * (c.b_m * s),
                    radius_m: c.radius_m * s,
                })
                .collect();
            b.volume_m3 = t.volume_m3 * s.powi(3);
            b.mass_kg = t.mass_kg * s.powi(3);
        }
        let (porosity, trimmed) = bed_porosities(
            &templates,
            &self.bodies,
            &self.container,
            &self.scene,
            self.stats.bed_height_m,
        );
        self.stats.porosity = porosity;
        self.stats.porosity_trimmed = if trimmed.is_finite() { trimmed } else { 0.0 };
        self.stats.capsules = self.bodies.iter().map(|b| b.capsules.len()).sum();
        self.templates = templates;
        self
    }

    /// Bodies of a simulation, with their world capsules.
    pub fn body_records(sim: &Sim) -> Vec<BodyRecord> {
        (0..sim.n_bodies())
            .map(|i| {
                let st = sim.body_state(i);
                let t = &sim.templates[st.template as usize];
                BodyRecord {
                    template: st.template,
                    scale: st.scale,
                    position_m: sim.position(i),
                    orientation: st.q,
                    velocity_m_per_s: sim.velocity(i),
                    angular_velocity_rad_per_s: sim.angular_velocity(i),
                    mass_kg: sim.mass(i),
                    volume_m3: t.volume_m3 * st.scale.powi(3),
                    capsules: sim
                        .body_capsules(i)
                        .iter()
                        .map(|c| WorldCapsule {
                            a_m: c.a,
                            b_m: c.b,
                            radius_m: c.radius,
                        })
                        .collect(),
                }
            })
            .collect()
    }
}

/// The porosity of the whole bed (floor to `top_m`) and of the bed less `[output]
/// core_trim_mm` at both ends (NaN when the bed is lower than twice that).
fn bed_porosities(
    templates: &[BodyTemplate],
    bodies: &[BodyRecord],
    container: &Container,
    scene: &super::SceneConfig,
    top_m: f64,
) -> (f64, f64) {
    let radius = container.radius_m;
    let trim = scene.output.core_trim_mm * 1e-3;
    (
        porosity_between(templates, bodies, radius, 0.0, top_m),
        porosity_between(templates, bodies, radius, trim, top_m - trim),
    )
}

/// Highest point of any body above the floor, m.
pub fn bed_top_m(bodies: &[BodyRecord]) -> f64 {
    bodies
        .iter()
        .flat_map(|b| b.capsules.iter())
        .map(|c| c.a_m.z.max(c.b_m.z) + c.radius_m)
        .fold(0.0, f64::max)
}

/// Porosity `ε = 1 − V_solid / V_domain` of the cylinder of radius `radius_m` between `z_lo`
/// and `z_hi` (SPEC §4). Bodies crossing a bounding plane are cut: spheres exactly (spherical
/// caps), clusters by the fraction of their interior sample points inside.
pub fn porosity_between(
    templates: &[BodyTemplate],
    bodies: &[BodyRecord],
    radius_m: f64,
    z_lo: f64,
    z_hi: f64,
) -> f64 {
    if z_hi <= z_lo {
        return f64::NAN;
    }
    let mut samples: Vec<Option<Vec<Vec3>>> = vec![None; templates.len()];
    let mut solid = 0.0;
    for b in bodies {
        let lo = b
            .capsules
            .iter()
            .map(|c| c.a_m.z.min(c.b_m.z) - c.radius_m)
            .fold(f64::INFINITY, f64::min);
        let hi = b
            .capsules
            .iter()
            .map(|c| c.a_m.z.max(c.b_m.z) + c.radius_m)
            .fold(f64::NEG_INFINITY, f64::max);
        if hi <= z_lo || lo >= z_hi {
            continue;
        }
        if lo >= z_lo && hi <= z_hi {
            solid += b.volume_m3;
            continue;
        }
        let t = &templates[b.template as usize];
        if t.sphere {
            let r = b.capsules[0].radius_m;
            let zc = b.capsules[0].a_m.z;
            let below = |c: f64| {
                let h = (c - (zc - r)).clamp(0.0, 2.0 * r);
                PI * h * h * (3.0 * r - h) / 3.0
            };
            solid += below(z_hi) - below(z_lo);
            continue;
        }
        let pts = samples[b.template as usize].get_or_insert_with(|| t.interior_samples(4000));
        let rm = b.orientation.matrix();
        let inside = pts
            .iter()
            .filter(|p| {
                let z = b.position_m.z + (rm * (**p * b.scale)).z;
                z > z_lo && z < z_hi
            })
            .count();
        solid += b.volume_m3 * inside as f64 / pts.len().max(1) as f64;
    }
    1.0 - solid / (PI * radius_m * radius_m * (z_hi - z_lo))
}
