//! The deck's input script `in.aggfab`: the template `in.aggfab.j2` (read it for the script's
//! structure) filled from a [`Deck`]. Numbers are formatted here, in Rust (`{:e}` keeps every
//! digit LAMMPS needs); the template only arranges them.

use super::deck::{
    ATOMS_DUMP, DATA_FILE, Deck, INPUT_FILE, LOG_FILE, MANIFEST_VERSION, PAIRS_DUMP, SCENE_FILE,
    TYPE_CLUMP, TYPE_LONE, atom_type, batch_file,
};
use super::plan::Protocol;
use crate::dem::SceneKind;
use serde::Serialize;

const TEMPLATE: &str = include_str!("in.aggfab.j2");

/// Most lifts of one pour batch (by a bounding diameter each) before the script stops with a
/// message: a batch that still touches bodies 20 diameters higher is in a full container.
const LIFT_MAX: u32 = 20;

/// One later pour batch.
#[derive(Serialize)]
struct Batch {
    /// 1-based, of `batch_count`.
    number: usize,
    first: usize,
    last: usize,
    time_s: String,
    step: u64,
    /// Steps from the previous batch to this one.
    run_steps: u64,
    /// `fix rigid/small` makes its bodies when it is defined: it is redefined over the grown
    /// group (it takes each body's motion from its atoms, so nothing is lost).
    unfix_rigid: bool,
    define_rigid: bool,
    file: String,
}

#[derive(Serialize)]
struct Pour {
    batch_count: usize,
    batches: Vec<Batch>,
    settle_min_steps: u64,
    settle_max_steps: u64,
    settle_rest_steps: u64,
    settle_ke: String,
    /// How far a batch that touches earlier bodies is raised per try, m, and how many tries.
    lift_m: String,
    lift_max: u32,
}

#[derive(Serialize)]
struct Compress {
    settle_steps: u64,
    gap: String,
    speed: f64,
    speed_e: String,
    target: f64,
    target_e: String,
    approach_max_steps: u64,
    hold_steps: u64,
    wall_piston: String,
    staged: Option<Staged>,
}

/// A staged release of the lattice (plan::StagedRelease), as the script's numbers.
#[derive(Serialize)]
struct Staged {
    layers: Vec<Layer>,
    layer_count: usize,
    at_start: usize,
    drop: String,
    gap: String,
    half_gap: String,
    two_reach: String,
    /// A block release: a check's first layer above the drop height is lowered to clear what
    /// is present, the next keep their spacing (dem::scene::release::Round).
    block: bool,
    /// The free-band rule of a block release, as a factor of the release condition `go`
    /// ("1": none).
    band: String,
    check_steps: u64,
    landed_dv: String,
    gravity_e: String,
    wait_max_steps: u64,
    wait_max_checks: u64,
    settle_factor: String,
    lattice_top: String,
    dt: String,
    /// Headroom above a released layer's reach kept in the box, m.
    box_margin: String,
}

#[derive(Serialize)]
struct Layer {
    /// 1-based over the whole lattice.
    number: usize,
    first: usize,
    last: usize,
    site_bottom: String,
    file: String,
}

#[derive(Serialize)]
struct Context {
    kind: &'static str,
    n: usize,
    body_name: String,
    spheres_per_capsule: String,
    atoms: u64,
    version: &'static str,
    input_file: &'static str,
    log_file: &'static str,
    pair_mass: String,
    wall_mass: String,
    comm_cutoff: String,
    data_file: &'static str,
    kn: String,
    kt: String,
    gamma_n: String,
    gamma_t: String,
    mu: f64,
    skin: String,
    dt: String,
    type_clump: u32,
    type_lone: u32,
    gravity: f64,
    wall_floor: String,
    wall_cylinder: String,
    clumps_at_start: bool,
    has_clumps: bool,
    has_loners: bool,
    /// Kinetic energy (translation + rotation) of the bodies, for the settle criterion.
    ke_terms: String,
    thermo_every: u64,
    pour: Option<Pour>,
    compress: Option<Compress>,
    pairs_dump: &'static str,
    atoms_dump: &'static str,
    piston_columns: &'static str,
    manifest_version: u32,
    scene_file: &'static str,
}

/// The input script of `deck`.
pub fn input_script(deck: &Deck) -> String {
    let mut env = minijinja::Environment::new();
    env.set_trim_blocks(true);
    env.set_keep_trailing_newline(true);
    // The template is part of the binary and the context is typed: a failure is a bug.
    env.add_template("in.aggfab", TEMPLATE)
        .expect("in.aggfab.j2 parses");
    env.get_template("in.aggfab")
        .and_then(|t| t.render(context(deck)))
        .expect("in.aggfab.j2 renders")
}

fn context(deck: &Deck) -> Context {
    let c = &deck.contact;
    let plan = &deck.plan;
    let n = deck.bodies.len();
    let has_clumps = deck.glued.iter().any(|g| g.spheres.len() > 1);
    let has_loners = deck.glued.iter().any(|g| g.spheres.len() == 1);
    let is_clump = |b: &super::deck::DeckBody| atom_type(deck, b.template) == TYPE_CLUMP;
    let wall = |style_args: &str, extra: &str| -> String {
        if c.wall_gamma_n_per_s > 0.0 {
            format!(
                "wall/gran{extra} granular hooke {:e} {:e} tangential linear_history {:e} {:e} {} damping mass_velocity limit_damping {style_args} contacts",
                c.kn_n_per_m,
                c.wall_gamma_n_per_s,
                c.kt_n_per_m,
                c.wall_gamma_t_per_s / c.wall_gamma_n_per_s,
                c.mu_wall
            )
        } else {
            format!(
                "wall/gran{extra} hooke/history {:e} {:e} 0 {:e} {} 1 {style_args} contacts",
                c.kn_n_per_m, c.kt_n_per_m, c.wall_gamma_t_per_s, c.mu_wall
            )
        }
    };
    let clumps_at_start = deck.bodies[..plan.batches[0].count].iter().any(is_clump);
    let mut ke_terms = Vec::new();
    if has_clumps {
        ke_terms.push("c_kerig+c_errig");
    }
    if has_loners {
        ke_terms.push("c_kelon+c_erlon");
    }
    // The largest body's bounding radius (scaled up by the polydispersity).
    let bounding_radius_m = deck
        .templates
        .iter()
        .map(|t| t.bounding_radius_m)
        .fold(0.0, f64::max)
        * (1.0 + deck.scene.particles.polydispersity);
    let (pour, compress) = match plan.protocol {
        Protocol::Pour {
            settle_min_steps,
            settle_max_steps,
            settle_ke_per_body_j,
        } => {
            let mut rigid_defined = clumps_at_start;
            let mut step = 0;
            let mut batches = Vec::new();
            for (bi, b) in plan.batches.iter().enumerate().skip(1) {
                let clumps_now = deck.bodies[b.first..b.first + b.count].iter().any(is_clump);
                let define_rigid = rigid_defined || clumps_now;
                batches.push(Batch {
                    number: bi + 1,
                    first: b.first + 1,
                    last: b.first + b.count,
                    time_s: format!("{:.6}", b.time_s),
                    step: b.step,
                    run_steps: b.step - step,
                    unfix_rigid: rigid_defined,
                    define_rigid,
                    file: batch_file(bi),
                });
                step = b.step;
                rigid_defined = define_rigid;
            }
            let pour = Pour {
                batch_count: plan.batches.len(),
                batches,
                settle_min_steps,
                settle_max_steps,
                settle_rest_steps: settle_max_steps.saturating_sub(settle_min_steps),
                settle_ke: format!("{settle_ke_per_body_j:e}"),
                lift_m: format!("{:e}", 2.0 * bounding_radius_m),
                lift_max: LIFT_MAX,
            };
            (Some(pour), None)
        }
        Protocol::Compress {
            settle_steps,
            piston_gap_m,
            piston_speed_m_per_s,
            target_force_n,
            approach_max_steps,
            hold_steps,
            ref release,
        } => {
            let staged = release.as_ref().map(|r| {
                let at_start = r.layers_at_start;
                Staged {
                    layers: r
                        .layers
                        .iter()
                        .enumerate()
                        .map(|(k, l)| Layer {
                            number: at_start + k + 1,
                            first: l.first + 1,
                            last: l.first + l.count,
                            site_bottom: format!("{:e}", l.site_bottom_m),
                            file: batch_file(k + 1),
                        })
                        .collect(),
                    layer_count: at_start + r.layers.len(),
                    at_start,
                    drop: format!("{:e}", r.drop_height_m),
                    gap: format!("{:e}", r.gap_m),
                    half_gap: format!("{:e}", 0.5 * r.gap_m),
                    two_reach: format!("{:e}", 2.0 * r.reach_m),
                    block: r.block_release,
                    band: if r.block_release {
                        format!(
                            "(v_btnew+{:e}-(c_ztop+{:e})>={:e})",
                            r.drop_height_m,
                            0.5 * r.gap_m,
                            0.5 * r.drop_height_m
                        )
                    } else {
                        "1".into()
                    },
                    check_steps: r.check_steps,
                    landed_dv: format!("{:e}", r.landed_dv_m_per_s),
                    gravity_e: format!("{:e}", deck.scene.time.gravity_m_per_s2),
                    wait_max_steps: r.wait_max_steps,
                    wait_max_checks: r.wait_max_steps.div_ceil(r.check_steps.max(1)),
                    settle_factor: format!("{:e}", r.settle_time_factor),
                    lattice_top: format!("{:e}", r.lattice_top_m),
                    dt: format!("{:e}", plan.dt_s),
                    box_margin: format!("{:e}", deck.box_m[2][0].abs()),
                }
            });
            let compress = Compress {
                settle_steps,
                gap: format!("{piston_gap_m:e}"),
                speed: piston_speed_m_per_s,
                speed_e: format!("{piston_speed_m_per_s:e}"),
                target: target_force_n,
                target_e: format!("{target_force_n:e}"),
                approach_max_steps,
                hold_steps,
                wall_piston: wall("region pist", "/region"),
                staged,
            };
            (None, Some(compress))
        }
    };
    Context {
        kind: plan.kind.name(),
        n,
        body_name: deck.body_name.clone(),
        spheres_per_capsule: deck
            .glued
            .iter()
            .map(|g| g.spheres_per_capsule.to_string())
            .collect::<Vec<_>>()
            .join("/"),
        atoms: deck.atoms,
        version: env!("CARGO_PKG_VERSION"),
        input_file: INPUT_FILE,
        log_file: LOG_FILE,
        pair_mass: format!("{:.6e}", 0.5 * c.reference_body_mass_kg),
        wall_mass: format!("{:.6e}", c.reference_body_mass_kg),
        comm_cutoff: format!("{:e}", deck.comm_cutoff_m),
        data_file: DATA_FILE,
        kn: format!("{:e}", c.kn_n_per_m),
        kt: format!("{:e}", c.kt_n_per_m),
        gamma_n: format!("{:e}", c.gamma_n_per_s),
        gamma_t: format!("{:e}", c.gamma_t_per_s),
        mu: c.mu,
        skin: format!("{:e}", deck.skin_m),
        dt: format!("{:e}", plan.dt_s),
        type_clump: TYPE_CLUMP,
        type_lone: TYPE_LONE,
        gravity: deck.scene.time.gravity_m_per_s2,
        wall_floor: wall("zplane 0.0 NULL", ""),
        wall_cylinder: wall(&format!("zcylinder {:e}", plan.container_radius_m), ""),
        clumps_at_start,
        has_clumps,
        has_loners,
        ke_terms: ke_terms.join("+"),
        thermo_every: ((0.01 / plan.dt_s).round() as u64).max(1),
        pour,
        compress,
        pairs_dump: PAIRS_DUMP,
        atoms_dump: ATOMS_DUMP,
        piston_columns: if plan.kind == SceneKind::Compress {
            " f_pist[1] f_pist[2] f_pist[3] f_pist[4]"
        } else {
            ""
        },
        manifest_version: MANIFEST_VERSION,
        scene_file: SCENE_FILE,
    }
}
