//! The scene's schedule without running it: which body enters when, where, how oriented and how
//! fast, and the phases that follow (SPEC §4 pour and compression), so that an input deck for
//! another engine replays the same scene.
//!
//! This mirrors the rules of [`crate::dem::scene`] draw for draw (same seed streams, same order
//! of random numbers), verified against a real [`SceneRun`] by the tests:
//! - **compression**: the lattice fill is a function of the seed alone, so the plan is exactly
//!   aggfab's initial state;
//! - **pour**: each batch's sites, orientations and velocities follow aggfab's rules with the
//!   batch's own random stream. aggfab rejects a site that comes within `2 r_b + gap` of a body
//!   still near the insertion height; the plan sees those bodies where free fall puts them (their
//!   real position unless they collided in the first batch interval), so a batch can differ
//!   from aggfab's only when such a collision moved a body across a rejection boundary. The
//!   batch times are aggfab's to the step.

// The insertions are dem::scene's own (its batch draws and random streams), so the deck's bodies are aggfab's.
use crate::dem::scene::{self, BodySpec, SceneRun, lattice_fill, pour_batch, time_step};
use crate::dem::{Fidelity, Quat, SceneConfig, SceneKind, Vec3};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// One body as it enters the scene.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Insertion {
    /// The step before which it is added (its state is at `time_s`). A layer of a staged
    /// compression held back ([`StagedRelease`]) has step and time 0 and its lattice site: the
    /// script decides when and how low it goes.
    pub step: u64,
    pub time_s: f64,
    pub template: u32,
    pub scale: f64,
    /// Centre of mass, m.
    pub position_m: Vec3,
    /// Body frame → world.
    pub orientation: Quat,
    pub velocity_m_per_s: Vec3,
}

/// Bodies that enter together.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Batch {
    pub step: u64,
    pub time_s: f64,
    /// First body (index into [`ScenePlan::bodies`]) and how many.
    pub first: usize,
    pub count: usize,
}

/// What happens after the insertions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Protocol {
    /// Settle for at least `settle_min_steps` after the last batch, then until the kinetic
    /// energy per body falls below `settle_ke_per_body_j`, at most `settle_max_steps`.
    Pour {
        settle_min_steps: u64,
        settle_max_steps: u64,
        settle_ke_per_body_j: f64,
    },
    /// Settle `settle_steps` from the start (with a staged `release`, the script counts the
    /// settle from the last layer's release instead: [`StagedRelease`]); put the piston
    /// `piston_gap_m` above the top of the bed and move it down at `piston_speed_m_per_s` until
    /// the packing pushes on it with `target_force_n` (at most `approach_max_steps`); hold it
    /// `hold_steps`.
    Compress {
        settle_steps: u64,
        piston_gap_m: f64,
        piston_speed_m_per_s: f64,
        target_force_n: f64,
        approach_max_steps: u64,
        hold_steps: u64,
        /// The lattice's layers held back (None: released whole at t = 0, SPEC's protocol).
        #[serde(default)]
        release: Option<StagedRelease>,
    },
}

/// A compression lattice too tall to drop whole, released layer by layer as aggfab does
/// ([`crate::dem::scene::release`]). The plan cannot know when the bed lets a layer go, so it
/// carries the rule and the deck's script applies it at run time: every `check_steps` steps,
/// the next layer goes once its sites' lowest point, lowered to at most `drop_height_m` above
/// the bed's top (the highest body that has landed on the bed), clears everything present by
/// half the lattice gap; with `block_release`, a check releases nothing until half the band
/// below the drop height is free. The settle then lasts `settle_time_factor·sqrt(2(lattice_top_m −
/// lowered)/g)` from the last release, `lowered` being how far the last layer was lowered.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StagedRelease {
    /// Lattice layers in the first batch (released at t = 0; absent from the first staged
    /// manifests, where it only numbered the script's layers).
    #[serde(default)]
    pub layers_at_start: usize,
    /// The layers after the first batch, in release order.
    pub layers: Vec<HeldLayer>,
    /// Largest fall of a layer's lowest point onto the bed's top, m.
    pub drop_height_m: f64,
    /// Free gap between neighbouring sites' reach spheres, m.
    pub gap_m: f64,
    /// Farthest a body reaches from its centre of mass, m.
    pub reach_m: f64,
    pub block_release: bool,
    pub check_steps: u64,
    /// Speed change, m/s, that tells a landed body from one in free fall.
    pub landed_dv_m_per_s: f64,
    pub settle_time_factor: f64,
    /// Highest point any body can reach from its lattice site, m.
    pub lattice_top_m: f64,
    /// Longest a layer may wait before the script stops with a message (a bed that never
    /// lets it go would otherwise end the run with the layer missing), steps.
    pub wait_max_steps: u64,
}

/// One layer held back: bodies `first .. first + count` of [`ScenePlan::bodies`] (at their
/// lattice sites there; the script lowers them when it releases them).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeldLayer {
    pub first: usize,
    pub count: usize,
    /// Lowest point its bodies can reach from their sites, m.
    pub site_bottom_m: f64,
}

/// A scene's schedule.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ScenePlan {
    pub kind: SceneKind,
    pub seed: u64,
    pub dt_s: f64,
    pub container_radius_m: f64,
    pub bodies: Vec<Insertion>,
    pub batches: Vec<Batch>,
    pub protocol: Protocol,
}

/// The first step (counted as the DEM counts time, accumulating `dt`) from step `from` at
/// time `t_from` whose time satisfies `reached`, and that time.
fn step_when(from: u64, t_from: f64, dt: f64, reached: impl Fn(f64) -> bool) -> (u64, f64) {
    let (mut s, mut t) = (from, t_from);
    while !reached(t) {
        t += dt;
        s += 1;
    }
    (s, t)
}

/// The schedule of `cfg` with the bodies of `spec` and `seed`, as aggfab's DEM would run it,
/// counted in steps of `dt_s` (`None`: the scene's own step; the phases then fall on aggfab's
/// steps exactly, otherwise within one step of its times).
pub fn plan_scene(
    cfg: &SceneConfig,
    spec: &BodySpec,
    seed: u64,
    dt_s: Option<f64>,
) -> Result<ScenePlan> {
    // The DEM's own checks (profile, templates, count, container fits a body) and its radius.
    let run = SceneRun::new(cfg, spec, seed, Fidelity::Paper)?;
    let rc = run.state.container_radius_m;
    let dt = match dt_s {
        Some(dt) => dt,
        None => time_step(cfg, spec)?.dt_s,
    };
    let g = cfg.time.gravity_m_per_s2;
    if cfg.load.is_some() {
        return Err(Error::input(
            "[load]",
            "the LAMMPS deck does not replay a design-load piston (the [load] phase)",
            "write the deck without a [load] (aggfab validate --load-model linear), and judge the design load by linear scaling",
        ));
    }
    match &cfg.protocol {
        scene::Protocol::Pour(p) => {
            let grid = p.batch_grid as usize;
            let poly = cfg.particles.polydispersity;
            // A body's reach towards the wall: its bounding sphere at most, its thinnest
            // capsule at least.
            let reach = [
                spec.templates
                    .iter()
                    .map(|t| t.bounding_radius_m)
                    .fold(0.0, f64::max)
                    * (1.0 + poly),
                spec.templates
                    .iter()
                    .flat_map(|t| t.capsules.iter().map(|c| c.radius_m))
                    .fold(f64::INFINITY, f64::min)
                    * (1.0 - poly),
            ];
            let e_wall = cfg.law().restitution_effective();
            let mut bodies: Vec<Insertion> = Vec::with_capacity(spec.count);
            let mut batches = Vec::new();
            let (mut step, mut t) = (0u64, 0.0f64);
            let mut b = 0u64;
            while bodies.len() < spec.count {
                let next = b as f64 * p.batch_interval_s;
                (step, t) = step_when(step, t, dt, |t| t >= next - 1e-12);
                let n = (grid * grid).min(spec.count - bodies.len());
                // Where the earlier bodies are now. The plan cannot see LAMMPS's run, so it
                // predicts: free fall, with the horizontal path reflected off the cylinder.
                // Without the reflection (as before 2026-12-17) bodies thrown at up to
                // 0.5 m/s were predicted up to 46 mm away from where they had bounced back to,
                // and a later batch was put on top of them (120 tetrapods, seed 1: overlaps
                // of 0.87 dp, a body launched out of the box, `rigid/small` "atoms missing").
                // Where a body touches the cylinder depends on its orientation, so each body
                // stands for two predictions: reflected where its bounding sphere touches and
                // where its thinnest capsule does (the site must clear both).
                let existing: Vec<Vec3> = bodies
                    .iter()
                    .flat_map(|e| {
                        let h = t - e.time_s;
                        let z = e.position_m.z + e.velocity_m_per_s.z * h - 0.5 * g * h * h;
                        reach.map(|r| {
                            let q = reflected_path(
                                [e.position_m.x, e.position_m.y],
                                [e.velocity_m_per_s.x, e.velocity_m_per_s.y],
                                h,
                                (rc - r).max(0.0),
                                e_wall,
                            );
                            Vec3::new(q[0], q[1], z)
                        })
                    })
                    .collect();
                let first = bodies.len();
                for d in pour_batch(cfg, spec, seed, b, first, n, rc, &existing)? {
                    bodies.push(Insertion {
                        step,
                        time_s: t,
                        template: d.template as u32,
                        scale: d.scale,
                        position_m: d.position_m,
                        orientation: orientation_of(spec, d.template, d.orientation),
                        velocity_m_per_s: d.velocity_m_per_s,
                    });
                }
                batches.push(Batch {
                    step,
                    time_s: t,
                    first,
                    count: n,
                });
                b += 1;
            }
            let t_last = t;
            let (s_min, _) = step_when(step, t, dt, |t| t - t_last >= p.settle_min_s);
            let (s_max, _) = step_when(step, t, dt, |t| t - t_last >= p.settle_max_s);
            Ok(ScenePlan {
                kind: SceneKind::Pour,
                seed,
                dt_s: dt,
                container_radius_m: rc,
                bodies,
                batches,
                protocol: Protocol::Pour {
                    settle_min_steps: s_min - step,
                    settle_max_steps: s_max - step,
                    settle_ke_per_body_j: p.settle_ke_per_body_j,
                },
            })
        }
        scene::Protocol::Compress(c) => {
            let dp = spec.dp_min_m();
            let len = spec.length_max_m() * (1.0 + cfg.particles.polydispersity);
            let fill = lattice_fill(cfg, spec, seed, rc)?;
            let release = scene::release::plan(cfg, spec, &fill);
            let top = fill.top_m;
            let staged = scene::release::is_staged(&release, &fill);
            let layer_len = fill.layer_len.max(1);
            let n_layers = fill.draws.len().div_ceil(layer_len);
            let site_bottom_m = |k: usize| fill.draws[k * layer_len].position_m.z - fill.reach_m;
            // aggfab's check at t = 0, by its own rule (dem::scene::release::Round): nothing has
            // landed (the bed's top is the floor) and nothing is present. Unstaged, every layer
            // goes then.
            let mut lowered_m = vec![0.0; n_layers];
            let mut at_start = n_layers;
            if staged {
                let mut round = scene::release::Round::new(&release, &fill, 0.0, f64::NEG_INFINITY);
                at_start = 0;
                while at_start < n_layers {
                    let Some(lower) = round.place(site_bottom_m(at_start)) else {
                        break;
                    };
                    lowered_m[at_start] = lower;
                    at_start += 1;
                }
            }
            let staged_release = staged.then(|| StagedRelease {
                layers_at_start: at_start,
                layers: (at_start..n_layers)
                    .map(|k| HeldLayer {
                        first: k * layer_len,
                        count: layer_len.min(fill.draws.len() - k * layer_len),
                        site_bottom_m: site_bottom_m(k),
                    })
                    .collect(),
                drop_height_m: release.drop_height_m,
                gap_m: fill.gap_m,
                reach_m: fill.reach_m,
                block_release: scene::release::is_block(&release, &fill),
                check_steps: scene::release::RELEASE_CHECK_STEPS,
                landed_dv_m_per_s: scene::release::LANDED_DV_M_PER_S,
                settle_time_factor: c.settle_time_factor,
                lattice_top_m: top,
                // Ten falls from the lattice's top: far longer than a layer waits for the one
                // below to fall a spacing and land.
                // (a whole number of checks: the script runs in chunks of one check)
                wait_max_steps: ((10.0 * (2.0 * top / g.max(1e-9)).sqrt() / dt).ceil() as u64)
                    .div_ceil(scene::release::RELEASE_CHECK_STEPS)
                    * scene::release::RELEASE_CHECK_STEPS,
            });
            let at_start_bodies = (at_start * layer_len).min(fill.draws.len());
            let bodies: Vec<Insertion> = fill
                .draws
                .into_iter()
                .enumerate()
                .map(|(i, d)| Insertion {
                    step: 0,
                    time_s: 0.0,
                    template: d.template as u32,
                    scale: d.scale,
                    position_m: d.position_m
                        - Vec3::new(
                            0.0,
                            0.0,
                            lowered_m.get(i / layer_len).copied().unwrap_or(0.0),
                        ),
                    orientation: orientation_of(spec, d.template, d.orientation),
                    velocity_m_per_s: d.velocity_m_per_s,
                })
                .collect();
            let gg = g.max(1e-9);
            // From t = 0 when the whole lattice went then (as aggfab: the top less how far the
            // last layer was lowered); a staged script counts it from its last release.
            let lowered_last = at_start.checked_sub(1).map_or(0.0, |k| lowered_m[k]);
            let settle_until = c.settle_time_factor * (2.0 * (top - lowered_last) / gg).sqrt();
            let (s_settle, _) = step_when(0, 0.0, dt, |t| t >= settle_until);
            // The piston starts half a diameter above a bed at most `top` high: it needs at most
            // that far to reach the floor.
            let travel = top + 0.5 * dp + len;
            let approach_max_steps = (travel / c.piston_speed_m_per_s / dt).ceil() as u64;
            let (s_hold, _) = step_when(0, 0.0, dt, |t| t >= c.hold_s);
            Ok(ScenePlan {
                kind: SceneKind::Compress,
                seed,
                dt_s: dt,
                container_radius_m: rc,
                batches: vec![Batch {
                    step: 0,
                    time_s: 0.0,
                    first: 0,
                    count: at_start_bodies,
                }],
                bodies,
                protocol: Protocol::Compress {
                    settle_steps: s_settle,
                    piston_gap_m: 0.5 * dp,
                    piston_speed_m_per_s: c.piston_speed_m_per_s,
                    target_force_n: c.target_force_n,
                    approach_max_steps,
                    hold_steps: s_hold,
                    release: staged_release,
                },
            })
        }
    }
}

/// Horizontal position after `h_s` of a centre starting at `q_m` with velocity `v_m_per_s`
/// inside a disc of radius `rho_m` about the axis, each bounce off its rim reversing the
/// normal velocity times the restitution `e` (tangential kept: friction is ignored).
fn reflected_path(q_m: [f64; 2], v_m_per_s: [f64; 2], h_s: f64, rho_m: f64, e: f64) -> [f64; 2] {
    let (mut v, mut left) = (v_m_per_s, h_s.max(0.0));
    // Start on the disc (a site is inside it; this guards the line test below).
    let n0 = q_m[0].hypot(q_m[1]);
    let mut q = if n0 > rho_m && n0 > 0.0 {
        [q_m[0] * rho_m / n0, q_m[1] * rho_m / n0]
    } else {
        q_m
    };
    // Each bounce keeps e of the normal speed: after a few dozen the chords are negligible and
    // the centre slides along the rim (below).
    for _ in 0..64 {
        let vv = v[0] * v[0] + v[1] * v[1];
        if vv <= 0.0 || left <= 0.0 {
            return q;
        }
        let qv = q[0] * v[0] + q[1] * v[1];
        let qq = q[0] * q[0] + q[1] * q[1];
        // Next time on the rim moving out: the larger root of |q + v τ| = ρ (0 when on the rim
        // moving out). From inside the disc the line always meets the rim, so a negative
        // discriminant is round-off of a centre on the rim.
        let tau = if qq >= rho_m * rho_m && qv > 0.0 {
            0.0
        } else {
            let disc = (qv * qv - vv * (qq - rho_m * rho_m)).max(0.0);
            ((-qv + disc.sqrt()) / vv).max(0.0)
        };
        if tau >= left {
            return [q[0] + v[0] * left, q[1] + v[1] * left];
        }
        q = [q[0] + v[0] * tau, q[1] + v[1] * tau];
        left -= tau;
        let n = q[0].hypot(q[1]);
        if n <= 0.0 {
            return q;
        }
        let (nx, ny) = (q[0] / n, q[1] / n);
        let vn = v[0] * nx + v[1] * ny;
        if vn > 0.0 {
            v = [v[0] - (1.0 + e) * vn * nx, v[1] - (1.0 + e) * vn * ny];
        }
    }
    // Sliding along the rim at the tangential speed for the time left.
    let n = q[0].hypot(q[1]);
    if n <= 0.0 {
        return q;
    }
    let (nx, ny) = (q[0] / n, q[1] / n);
    let vt = -v[0] * ny + v[1] * nx;
    let a = ny.atan2(nx) + vt * left / rho_m;
    [rho_m * a.cos(), rho_m * a.sin()]
}

/// The DEM keeps spheres at the identity orientation (it is irrelevant to them) and normalises
/// the others.
fn orientation_of(spec: &BodySpec, template: usize, q: Quat) -> Quat {
    if spec.templates[template].sphere {
        Quat::IDENTITY
    } else {
        q.normalized()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::BodyTemplate;
    use crate::geometry::{Resolution, Shape, ShapeKind};

    /// Every built-in shape at its study AR (the tetrahedron as printed), dp 5 mm.
    fn templates() -> Vec<(ShapeKind, BodyTemplate)> {
        [
            (ShapeKind::Sphere, 1.0),
            (ShapeKind::Tetrapod, 4.5),
            (ShapeKind::Dolos, 3.0),
            (ShapeKind::Tetrahedron, 20.0 / 3.0 + 1.0),
            (ShapeKind::Star, 3.0),
            (ShapeKind::Cross, 3.0),
        ]
        .into_iter()
        .map(|(k, ar)| {
            let dp = if k == ShapeKind::Tetrahedron {
                3.0
            } else {
                5.0
            };
            let s = Shape::build(k, ar, dp).unwrap();
            (
                k,
                BodyTemplate::from_shape(&s, 1000.0, Resolution::Coarse).unwrap(),
            )
        })
        .collect()
    }

    /// The bodies a real run holds right after `insert`ing (its phase logic, before any step).
    fn compare(cfg: &SceneConfig, spec: &BodySpec, plan: &ScenePlan, name: &str) {
        let mut run = SceneRun::new(cfg, spec, plan.seed, Fidelity::Paper).unwrap();
        assert_eq!(
            run.state.container_radius_m, plan.container_radius_m,
            "{name}"
        );
        let mut seen = 0;
        for batch in &plan.batches {
            while run.sim.steps() < batch.step {
                run.advance_phase().unwrap();
                run.sim.step().unwrap();
            }
            run.advance_phase().unwrap();
            assert_eq!(
                run.sim.n_bodies(),
                batch.first + batch.count,
                "{name}: batch size"
            );
            for (k, want) in plan.bodies[batch.first..batch.first + batch.count]
                .iter()
                .enumerate()
            {
                let i = batch.first + k;
                assert_eq!(
                    run.sim.position(i),
                    want.position_m,
                    "{name}: body {i} position"
                );
                assert_eq!(
                    run.sim.velocity(i),
                    want.velocity_m_per_s,
                    "{name}: body {i} velocity"
                );
                assert_eq!(
                    run.sim.orientation(i),
                    want.orientation,
                    "{name}: body {i} orientation"
                );
                assert_eq!(
                    run.sim.body_state(i).scale,
                    want.scale,
                    "{name}: body {i} scale"
                );
                assert_eq!(
                    run.sim.body_state(i).template,
                    want.template,
                    "{name}: body {i} template"
                );
            }
            seen += batch.count;
            run.sim.step().unwrap();
        }
        // A staged lattice's held layers enter when the script lets them.
        let held: usize = match &plan.protocol {
            Protocol::Compress {
                release: Some(r), ..
            } => r.layers.iter().map(|l| l.count).sum(),
            _ => 0,
        };
        assert_eq!(seen + held, spec.count, "{name}");
    }

    /// A centre thrown along a diameter: straight until the rim (ρ/v), back at e·v, again at
    /// the far rim after 2ρ/(e·v), then forward at e²·v (closed form; round-off tolerance).
    #[test]
    fn the_reflected_path_bounces_off_the_rim_with_the_restitution() {
        let (rho, v, e) = (0.02, 0.5, 0.4);
        let t1 = rho / v;
        let t2 = t1 + 2.0 * rho / (e * v);
        let at = |h: f64| reflected_path([0.0, 0.0], [v, 0.0], h, rho, e);
        let close = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() + (a[1] - b[1]).abs() < 1e-12;
        let h = 0.5 * t1;
        assert!(close(at(h), [v * h, 0.0]), "{:?}", at(h));
        let h = t1 + 0.03;
        assert!(close(at(h), [rho - e * v * (h - t1), 0.0]), "{:?}", at(h));
        let h = t2 + 0.05;
        assert!(
            close(at(h), [-rho + e * e * v * (h - t2), 0.0]),
            "{:?}",
            at(h)
        );
        // Off-axis: the path stays inside the disc, and a chord that misses the rim is straight.
        for k in 1..200 {
            let q = reflected_path([0.005, -0.01], [0.3, 0.4], 0.002 * k as f64, rho, e);
            assert!(q[0].hypot(q[1]) <= rho * (1.0 + 1e-12), "{q:?}");
        }
        let q = reflected_path([0.0, 0.0], [0.1, 0.0], 0.1, rho, e);
        assert!(close(q, [0.01, 0.0]), "{q:?}");
    }

    /// A lattice too tall to drop whole (an impact allowance of 0.001 dp: the drop height is
    /// the lattice gap): the plan's first batch is what aggfab releases at t = 0 (its bodies
    /// where aggfab puts them), and the held layers are the rest, in order, at their sites,
    /// with their sites' lowest points.
    #[test]
    fn a_staged_lattice_plans_aggfabs_first_release_and_holds_back_the_rest() {
        let (_, t) = templates()
            .into_iter()
            .find(|(k, _)| *k == ShapeKind::Star)
            .unwrap();
        let cfg = SceneConfig::parse(
            "[scene]\nkind = \"compress\"\n[container]\ndiameter_mm = 60.0\n[compress]\nrelease_impact_overlap_dp = 0.001\n",
            "test",
            None,
        )
        .unwrap();
        let spec = BodySpec::single(t, 30);
        let plan = plan_scene(&cfg, &spec, 2, None).unwrap();
        let Protocol::Compress {
            release: Some(r), ..
        } = &plan.protocol
        else {
            panic!("not staged: {:?}", plan.protocol)
        };
        compare(&cfg, &spec, &plan, "staged star");
        let fill = lattice_fill(&cfg, &spec, 2, plan.container_radius_m).unwrap();
        let mut next = plan.batches[0].count;
        assert!(next > 0 && !r.layers.is_empty());
        for l in &r.layers {
            assert_eq!(l.first, next);
            assert_eq!(
                l.site_bottom_m,
                fill.draws[l.first].position_m.z - fill.reach_m
            );
            for (i, b) in plan.bodies[l.first..l.first + l.count].iter().enumerate() {
                assert_eq!(
                    b.position_m,
                    fill.draws[l.first + i].position_m,
                    "held at its site"
                );
            }
            next += l.count;
        }
        assert_eq!(next, 30);
    }

    #[test]
    fn the_deck_planners_bodies_equal_a_real_scene_runs_for_every_built_in_shape() {
        for (kind, t) in templates() {
            // Compression: the whole lattice (the lopsided tetrahedron needs the reach rule
            // that the planner's own copy once lacked).
            let cfg = SceneConfig::parse(
                "[scene]\nkind = \"compress\"\n[compress]\nlattice_gap_dp = 1.5\n",
                "test",
                None,
            )
            .unwrap();
            let spec = BodySpec::single(t.clone(), 40);
            let plan = plan_scene(&cfg, &spec, 3, None).unwrap();
            compare(&cfg, &spec, &plan, &format!("compress {}", kind.name()));
            // Pour: two batches of 3 × 3 and the start of a third, at their steps. A batch can
            // differ only where the planner's prediction of the earlier bodies (free fall with
            // bounces off the cylinder, for its bounding sphere and its thinnest capsule) and
            // their real positions fall on different sides of a site's rejection boundary
            // (module doc); 0.3 s apart, the previous batch has fallen ~440 mm, below the 4
            // bounding radii the insertion looks at for every built-in shape (the tetrapod's
            // reach makes 4 radii ~200 mm, which a 0.2 s gap did not clear once the prediction
            // bounced off the wall), so every batch must be aggfab's.
            let cfg = SceneConfig::parse(
                "[scene]\nkind = \"pour\"\n[pour]\ninsertion_height_mm = 500.0\nbatch_interval_s = 0.3\n",
                "test",
                None,
            )
            .unwrap();
            let spec = BodySpec::single(t, 20);
            let plan = plan_scene(&cfg, &spec, 3, None).unwrap();
            assert_eq!(plan.batches.len(), 3);
            compare(&cfg, &spec, &plan, &format!("pour {}", kind.name()));
        }
    }
}
