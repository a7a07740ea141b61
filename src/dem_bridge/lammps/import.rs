//! Reads a LAMMPS run of an aggfab deck back into a [`Packing`], so that the bridge's analysis
//! and verdict run on it unchanged.
//!
//! - **Bodies**: each molecule's sphere centres are fitted (Kabsch, least squares) with the
//!   body-frame layout of its template at its scale; the fit gives the body's centre of mass
//!   and orientation, and the body is rebuilt as the template's *capsules* in that pose, so that
//!   porosity and stresses use the true capsule volume. The largest fit residual is reported
//!   (LAMMPS keeps bodies rigid to round-off; a large residual means atoms and manifest
//!   disagree, which is an error). Velocity from the atoms, spin from their `omega`.
//! - **Contacts between bodies**: each touching sphere pair of `final_pairs.dump` (forces of
//!   `compute pair/local` at the final state; duplicates that `newton off` gives across ranks
//!   dropped) is assigned to its two bodies and to the capsules its spheres belong to. The
//!   sphere contacts of one physical touch (same body pair, points within a radius, normals
//!   within 45°: the DEM's rule) are merged into one contact ([`super::contacts`]): forces
//!   summed, the point at their force-weighted mean, the largest overlap. The raw sphere-pair
//!   count is reported.
//! - **Wall contacts**: from the per-atom contact arrays of the wall fixes (`contacts` keyword),
//!   one per sphere.

use super::contacts::merge_physical;
use super::deck::{
    ATOMS_DUMP, Deck, LOG_FILE, MANIFEST_FILE, MANIFEST_VERSION, PAIRS_DUMP, SCENE_FILE,
};
use super::dumps::{Dump, bad, loop_time_s, num, parse_dump, parse_scene, read};
pub use super::pose::{fit_rigid, quat_from_matrix};
use crate::dem::packing::{self, BodyRecord, ContactRecord, Container, RunFigures, WorldCapsule};
use crate::dem::{Packing, Quat, SceneKind, Vec3};
use crate::error::{Error, Result};
use serde::Serialize;
use std::collections::HashMap;
use std::path::Path;

/// Figures of the import itself.
#[derive(Clone, Debug, Serialize)]
pub struct ImportReport {
    pub atoms: usize,
    pub bodies: usize,
    /// Touching sphere pairs between different bodies.
    pub sphere_contacts: usize,
    /// The same merged per capsule pair.
    pub capsule_contacts: usize,
    /// The same merged per physical contact (what the analysis sees, as for aggfab's runs).
    #[serde(default)]
    pub physical_contacts: usize,
    /// Physical contacts with walls.
    pub wall_contacts: usize,
    /// Rows of the pair dump listed twice (pairs across MPI ranks with `newton off`).
    pub duplicate_pair_rows: usize,
    /// Largest distance between a sphere and where the fitted rigid body puts it, m.
    pub max_fit_residual_m: f64,
    /// MPI ranks of the run (from `log.lammps`; 0 without a log).
    pub ranks: usize,
    pub steps: u64,
    pub simulated_s: f64,
    /// Sum of the LAMMPS loop times in `log.lammps` (0 when there is no log), s.
    pub lammps_loop_s: f64,
    pub settled: bool,
}

/// A LAMMPS run, read back.
#[derive(Clone, Debug)]
pub struct Imported {
    pub deck: Deck,
    pub packing: Packing,
    pub report: ImportReport,
}

/// Per atom: body index, capsule index in its template, radius, position.
#[derive(Clone, Copy)]
struct AtomRef {
    body: usize,
    capsule: u32,
    radius: f64,
    x: Vec3,
}

/// For each sphere of a glued template, the first capsule whose axis it lies on.
fn sphere_capsules(deck: &Deck, template: usize) -> Vec<u32> {
    let t = &deck.templates[template];
    deck.glued[template]
        .spheres
        .iter()
        .map(|s| {
            t.capsules
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    let d = crate::geometry::capsule::point_segment_distance(
                        &s.centre_m,
                        &c.a_m,
                        &c.b_m,
                    );
                    (i, d)
                })
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map_or(0, |(i, _)| i as u32)
        })
        .collect()
}

/// Reads the deck manifest of `dir`.
pub fn read_deck(dir: &Path) -> Result<Deck> {
    let p = dir.join(MANIFEST_FILE);
    let text = read(&p).map_err(|_| {
        Error::input(
            p.display().to_string(),
            "missing or unreadable",
            "give the directory that `aggfab validate --lammps-deck DIR` wrote",
        )
    })?;
    let deck: Deck = serde_json::from_str(&text).map_err(|e| {
        Error::input(
            p.display().to_string(),
            format!("not an aggfab deck manifest ({e})"),
            "write the deck again with `aggfab validate --lammps-deck DIR`",
        )
    })?;
    if deck.version != MANIFEST_VERSION {
        return Err(Error::input(
            p.display().to_string(),
            format!(
                "manifest version {} (this aggfab reads {MANIFEST_VERSION})",
                deck.version
            ),
            "write the deck again with this aggfab",
        ));
    }
    if deck.bodies.len() != deck.plan.bodies.len()
        || deck.glued.len() != deck.templates.len()
        || deck
            .bodies
            .iter()
            .any(|b| b.template as usize >= deck.templates.len())
    {
        return Err(Error::input(
            p.display().to_string(),
            "bodies, templates and the schedule disagree",
            "write the deck again with `aggfab validate --lammps-deck DIR`",
        ));
    }
    Ok(deck)
}

/// Reads the LAMMPS result in `dir` (the deck directory after the run).
pub fn import(dir: &Path) -> Result<Imported> {
    let deck = read_deck(dir)?;
    let scene_path = dir.join(SCENE_FILE);
    let scene = parse_scene(&scene_path, &read(&scene_path)?)?;
    let atoms_path = dir.join(ATOMS_DUMP);
    let atoms = parse_dump(&atoms_path, &read(&atoms_path)?, "NUMBER OF ATOMS", "ATOMS")?;
    let pairs_path = dir.join(PAIRS_DUMP);
    let pairs = parse_dump(
        &pairs_path,
        &read(&pairs_path)?,
        "NUMBER OF ENTRIES",
        "ENTRIES",
    )?;
    let (loop_s, ranks) = std::fs::read_to_string(dir.join(LOG_FILE))
        .map(|t| loop_time_s(&t))
        .unwrap_or((0.0, 0));
    build_packing(
        deck,
        &scene_path,
        &scene,
        &atoms_path,
        &atoms,
        &pairs_path,
        &pairs,
        (loop_s, ranks),
    )
}

#[allow(clippy::too_many_arguments)]
fn build_packing(
    deck: Deck,
    scene_path: &Path,
    scene: &HashMap<String, String>,
    atoms_path: &Path,
    atoms: &Dump,
    pairs_path: &Path,
    pairs: &Dump,
    (loop_s, ranks): (f64, usize),
) -> Result<Imported> {
    let n_atoms = deck.atoms as usize;
    if atoms.rows.len() != n_atoms {
        return Err(bad(
            atoms_path,
            format!(
                "{} atoms where the deck has {n_atoms} (atoms were lost, or this is another deck's dump)",
                atoms.rows.len()
            ),
        ));
    }
    let c = |name: &str| atoms.col(atoms_path, name);
    let (cid, cmol, crad) = (c("id")?, c("mol")?, c("radius")?);
    let (cx, cy, cz) = (c("x")?, c("y")?, c("z")?);
    let (cvx, cvy, cvz) = (c("vx")?, c("vy")?, c("vz")?);
    let (cwx, cwy, cwz) = (c("omegax")?, c("omegay")?, c("omegaz")?);
    let kind = deck.scene.kind();
    let mut wall_cols = vec![(0u32, c("f_floor[1]")?), (1u32, c("f_cyl[1]")?)];
    if kind == SceneKind::Compress {
        wall_cols.push((2u32, c("f_pist[1]")?));
    }
    // Rows by atom id.
    let mut by_id: Vec<Option<usize>> = vec![None; n_atoms + 1];
    for (r, row) in atoms.rows.iter().enumerate() {
        let id = row[cid];
        if id < 1.0 || id > n_atoms as f64 || id.fract() != 0.0 || by_id[id as usize].is_some() {
            return Err(bad(
                atoms_path,
                format!("atom id {id} is outside 1..={n_atoms} or repeated"),
            ));
        }
        by_id[id as usize] = Some(r);
    }
    let caps_of: Vec<Vec<u32>> = (0..deck.templates.len())
        .map(|t| sphere_capsules(&deck, t))
        .collect();
    let mut refs: Vec<Option<AtomRef>> = vec![None; n_atoms + 1];
    let mut bodies = Vec::with_capacity(deck.bodies.len());
    let mut max_resid: f64 = 0.0;
    for (bi, b) in deck.bodies.iter().enumerate() {
        let t = &deck.templates[b.template as usize];
        let g = &deck.glued[b.template as usize];
        let s = b.scale;
        let mut p = Vec::with_capacity(b.atoms as usize);
        let mut q = Vec::with_capacity(b.atoms as usize);
        let mut v_sum = Vec3::zeros();
        let mut w_sum = Vec3::zeros();
        let mut m_sum = 0.0;
        let mut rows = Vec::with_capacity(b.atoms as usize);
        for (k, sp) in g.spheres.iter().enumerate() {
            let id = b.first_atom as usize + k;
            let row = by_id[id].map(|r| &atoms.rows[r]).ok_or_else(|| {
                bad(
                    atoms_path,
                    format!("atom {id} of body {} is missing", bi + 1),
                )
            })?;
            if row[cmol] != b.mol as f64 {
                return Err(bad(
                    atoms_path,
                    format!(
                        "atom {id} is in molecule {} where the deck has body {}: the dump is not of this deck",
                        row[cmol], b.mol
                    ),
                ));
            }
            p.push(sp.centre_m * s);
            let x = Vec3::new(row[cx], row[cy], row[cz]);
            q.push(x);
            let m = sp.mass_kg;
            v_sum += Vec3::new(row[cvx], row[cvy], row[cvz]) * m;
            w_sum += Vec3::new(row[cwx], row[cwy], row[cwz]);
            m_sum += m;
            rows.push((id, row[crad], x));
        }
        let (rot, pos) = fit_rigid(&p, &q);
        for (a, b) in p.iter().zip(&q) {
            max_resid = max_resid.max((rot * a + pos - b).norm());
        }
        for (k, (id, radius, x)) in rows.into_iter().enumerate() {
            refs[id] = Some(AtomRef {
                body: bi,
                capsule: caps_of[b.template as usize][k],
                radius,
                x,
            });
        }
        let orientation = if t.sphere {
            Quat::IDENTITY
        } else {
            quat_from_matrix(&rot)
        };
        let omega = w_sum / g.spheres.len() as f64;
        // The mass-weighted mean atom velocity is the velocity of the spheres' centre of mass;
        // move it to the union's COM (they coincide when the masses carry the COM).
        let sph_com = q
            .iter()
            .zip(&g.spheres)
            .map(|(x, sp)| x * sp.mass_kg)
            .sum::<Vec3>()
            / m_sum;
        let velocity = v_sum / m_sum + omega.cross(&(pos - sph_com));
        let capsules = t
            .capsules
            .iter()
            .map(|c| WorldCapsule {
                a_m: rot * (c.a_m * s) + pos,
                b_m: rot * (c.b_m * s) + pos,
                radius_m: c.radius_m * s,
            })
            .collect();
        bodies.push(BodyRecord {
            template: b.template,
            scale: s,
            position_m: pos,
            orientation,
            velocity_m_per_s: velocity,
            angular_velocity_rad_per_s: omega,
            mass_kg: t.mass_kg * s * s * s,
            volume_m3: t.volume_m3 * s * s * s,
            capsules,
        });
    }
    let r_min = deck
        .glued
        .iter()
        .flat_map(|g| g.spheres.iter().map(|s| s.radius_m))
        .fold(f64::INFINITY, f64::min)
        * (1.0 - deck.scene.particles.polydispersity);
    if max_resid > 0.01 * r_min {
        return Err(bad(
            atoms_path,
            format!(
                "the spheres of a body are {:.3e} m off its rigid layout: the dump does not match the deck",
                max_resid
            ),
        ));
    }

    // Pair contacts, merged per capsule pair.
    let pc = |name: &str| pairs.col(pairs_path, name);
    let (c1, c2) = (pc("c_pid[1]")?, pc("c_pid[2]")?);
    let (cfx, cfy, cfz) = (pc("c_pfo[3]")?, pc("c_pfo[4]")?, pc("c_pfo[5]")?);
    let (cp1, cp2, cp3) = (pc("c_pfo[6]")?, pc("c_pfo[7]")?, pc("c_pfo[8]")?);
    #[derive(Default)]
    struct Acc {
        f_on_j_normal: Vec3,
        f_on_j_tangential: Vec3,
        point_weighted: Vec3,
        weight: f64,
        overlap: f64,
        normal_sum: Vec3,
    }
    let mut merged: HashMap<(usize, u32, usize, u32), Acc> = HashMap::new();
    let mut order: Vec<(usize, u32, usize, u32)> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    let (mut duplicates, mut sphere_contacts) = (0usize, 0usize);
    for row in &pairs.rows {
        let (i1, i2) = (row[c1], row[c2]);
        let ok = |v: f64| v >= 1.0 && v <= n_atoms as f64 && v.fract() == 0.0;
        if !ok(i1) || !ok(i2) {
            return Err(bad(
                pairs_path,
                format!("atom ids {i1} {i2} are not atoms of this deck"),
            ));
        }
        let (a, b) = (i1 as usize, i2 as usize);
        let key = (a.min(b), a.max(b));
        if !seen.insert(key) {
            duplicates += 1;
            continue;
        }
        let (ra, rb) = (
            refs[a].expect("every atom mapped"),
            refs[b].expect("mapped"),
        );
        if ra.body == rb.body {
            continue;
        }
        let d = rb.x - ra.x;
        let dist = d.norm();
        let overlap = ra.radius + rb.radius - dist;
        if overlap <= 0.0 || dist <= 0.0 {
            continue;
        }
        sphere_contacts += 1;
        let n = d / dist;
        // pair/local: fx..fz is the normal force on atom 1, p1..p3 the tangential force on it.
        let f1_n = Vec3::new(row[cfx], row[cfy], row[cfz]);
        let f1_t = Vec3::new(row[cp1], row[cp2], row[cp3]);
        let point = ra.x + n * (ra.radius - 0.5 * overlap);
        // Orient every merged contact from the lower body index to the higher.
        let (lo, hi, sign) = if ra.body < rb.body {
            ((ra.body, ra.capsule), (rb.body, rb.capsule), 1.0)
        } else {
            ((rb.body, rb.capsule), (ra.body, ra.capsule), -1.0)
        };
        let k = (lo.0, lo.1, hi.0, hi.1);
        let e = merged.entry(k).or_insert_with(|| {
            order.push(k);
            Acc::default()
        });
        // Force on the higher body ("j") is −(force on atom 1) when atom 1 is the lower one.
        e.f_on_j_normal += -f1_n * sign;
        e.f_on_j_tangential += -f1_t * sign;
        let w = f1_n.norm().max(1e-300);
        e.point_weighted += point * w;
        e.weight += w;
        e.overlap = e.overlap.max(overlap);
        e.normal_sum += n * sign;
    }
    let mut contacts = Vec::with_capacity(order.len());
    for k in &order {
        let e = &merged[k];
        let fnv = e.f_on_j_normal;
        let fn_mag = fnv.norm();
        let normal = if fn_mag > 0.0 {
            fnv / fn_mag
        } else {
            e.normal_sum.normalize()
        };
        contacts.push(ContactRecord {
            body_i: k.0 as u32,
            body_j: Some(k.2 as u32),
            wall: None,
            point_m: e.point_weighted / e.weight,
            normal,
            fn_n: fn_mag,
            ft_n: e.f_on_j_tangential,
            overlap_m: e.overlap,
        });
    }
    let capsule_contacts = contacts.len();

    // Wall contacts, one per sphere.
    let rc = deck.plan.container_radius_m;
    let piston_z = num(scene_path, scene, "piston_z_m")?;
    for row in &atoms.rows {
        let id = row[cid] as usize;
        let a = refs[id].expect("mapped");
        for &(wall, col) in &wall_cols {
            if row[col] < 0.5 {
                continue;
            }
            let f = Vec3::new(row[col + 1], row[col + 2], row[col + 3]);
            let (n_into, overlap) = match wall {
                0 => (Vec3::z(), a.radius - a.x.z),
                1 => {
                    let rho = (a.x.x * a.x.x + a.x.y * a.x.y).sqrt().max(1e-300);
                    (
                        Vec3::new(-a.x.x / rho, -a.x.y / rho, 0.0),
                        a.radius + rho - rc,
                    )
                }
                _ => (-Vec3::z(), a.radius - (piston_z - a.x.z)),
            };
            let fnorm = f.dot(&n_into);
            contacts.push(ContactRecord {
                body_i: a.body as u32,
                body_j: None,
                wall: Some(wall),
                point_m: a.x - n_into * (a.radius - 0.5 * overlap.max(0.0)),
                normal: n_into,
                fn_n: fnorm,
                ft_n: f - n_into * fnorm,
                overlap_m: overlap,
            });
        }
    }

    // One record per physical contact, as aggfab's DEM reports them. LAMMPS applied every
    // sphere contact, so a merged record carries the sum of its members' forces.
    let radius_of = |b: u32| {
        bodies[b as usize]
            .capsules
            .iter()
            .map(|c| c.radius_m)
            .fold(f64::INFINITY, f64::min)
    };
    let contacts = merge_physical(contacts, radius_of);
    let physical_contacts = contacts.iter().filter(|c| c.body_j.is_some()).count();
    let wall_contacts = contacts.len() - physical_contacts;

    // Container, porosity and run figures, as the DEM's own packing reports them.
    let floor_force = num(scene_path, scene, "floor_force_n")?;
    let piston_force = num(scene_path, scene, "piston_force_n")?;
    let steps = num(scene_path, scene, "step")? as u64;
    let time_s = num(scene_path, scene, "time_s")?;
    let settled = num(scene_path, scene, "settled")? > 0.5;
    let ke_body = scene
        .get("kinetic_energy_per_body_j")
        .and_then(|v| v.parse::<f64>().ok())
        .unwrap_or(f64::NAN);
    let cfg = &deck.scene;
    let top = match kind {
        SceneKind::Compress => piston_z,
        SceneKind::Pour => packing::bed_top_m(&bodies),
    };
    let n = bodies.len();
    let mut warnings = deck.warnings.clone();
    if kind == SceneKind::Compress && !settled {
        warnings.push("the LAMMPS piston did not reach the target force".to_string());
    }
    let run = RunFigures {
        steps,
        simulated_s: time_s,
        wall_s: loop_s,
        body_steps: n as u64 * steps,
        capsule_steps: 0,
        threads: ranks,
        seed: deck.plan.seed,
        dt_s: deck.plan.dt_s,
        tcol_s: 0.0,
        dt_stable_max_s: 0.0,
        integrator: "lammps rigid/small".to_string(),
        fidelity: deck.fidelity.name().to_string(),
        kinetic_energy_j: ke_body * n as f64,
        max_overlap_dp_run: None,
        neighbor_builds: 0,
        pair_steps_listed: 0,
        pair_steps_skipped: 0,
        settled,
        stop_reason: format!("LAMMPS run of {} steps ({} ranks)", steps, ranks),
        features: None,
        memory_bytes: 0,
        warnings,
        phases: Vec::new(),
    };
    let container = Container {
        radius_m: rc,
        floor_z_m: 0.0,
        height_m: cfg.container.height_mm.map_or(top, |h| h * 1e-3),
        piston_z_m: (kind == SceneKind::Compress).then_some(piston_z),
        piston_force_n: (kind == SceneKind::Compress).then_some(piston_force),
        floor_force_n: floor_force,
    };
    let report = ImportReport {
        atoms: n_atoms,
        bodies: n,
        sphere_contacts,
        capsule_contacts,
        physical_contacts,
        wall_contacts,
        duplicate_pair_rows: duplicates,
        max_fit_residual_m: max_resid,
        ranks,
        steps,
        simulated_s: time_s,
        lammps_loop_s: loop_s,
        settled,
    };
    let packing = Packing::assemble(
        deck.templates.clone(),
        bodies,
        contacts,
        container,
        deck.scene.clone(),
        top,
        run,
    );
    Ok(Imported {
        deck,
        packing,
        report,
    })
}
