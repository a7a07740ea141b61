//! The `fast` model: a frame of Timoshenko beams along the capsule skeleton.
//!
//! Every capsule is a beam of its own circular section along its axis. Nodes sit at the cap
//! centres, where axes meet (shared cap centres, crossing centres of stars, the dolos' joints),
//! and at the projection of each contact point on the axis of the capsule it touches; the
//! contact force acts there with the moment of its offset. Capsules of one particle whose axes
//! do not meet but whose bodies overlap are joined by a rigid link between their closest axis
//! points. The residual of the loads is balanced by inertia relief over nodal masses (the beam
//! volumes, lumped half to each end, with their rotary inertia), one node is clamped (its
//! reaction is then zero to round-off) and the frame is solved densely (a particle has at most
//! a few hundred DOFs). Units: mm, N, MPa.

use super::beam::{self, Section, Vec12};
use super::loads::ContactLoad;
use crate::error::{Error, Result};
use crate::geometry::{Capsule, Vec3};
use nalgebra::{DMatrix, DVector, Matrix3};

/// Links between overlapping capsules are this many times stiffer than a beam of the larger one.
const RIGID_LINK_FACTOR: f64 = 1e3;

/// One beam element.
#[derive(Clone, Debug)]
pub struct Element {
    pub nodes: [usize; 2],
    /// The capsule it lies on, and its span of the capsule's axis (0 at `a`, 1 at `b`); `None`
    /// for a rigid link.
    pub capsule: Option<usize>,
    pub t: [f64; 2],
    pub section: Section,
    pub rot: Matrix3<f64>,
    pub length_mm: f64,
}

/// The solved frame: nodes, elements and each element's end resultants.
#[derive(Clone, Debug)]
pub struct Frame {
    pub nodes_mm: Vec<Vec3>,
    pub elements: Vec<Element>,
    /// `[N, Vy, Vz, T, My, Mz]` at the first and the second end of each element (N, N·mm).
    pub resultants: Vec<([f64; 6], [f64; 6])>,
    /// Residual force (N) and moment about the lumped centre of mass (N·mm) removed by inertia
    /// relief.
    pub residual_force_n: Vec3,
    pub residual_moment_n_mm: Vec3,
    pub centre_mm: Vec3,
    /// Largest reaction at the clamped node after relief (N): round-off only.
    pub clamp_reaction_n: f64,
}

/// Closest points of segments `p1–q1` and `p2–q2`: parameters `(s, t)`, the DEM's
/// [`crate::dem::segment::closest_parameters`] (Ericson 2005, §5.1.9) except for parallel
/// segments, where the frame takes the middle of the first (`s = ½`, then the nearest `t`): a
/// joint between parallel rods is placed at their overlap's middle rather than at an end.
pub fn closest_parameters(p1: &Vec3, q1: &Vec3, p2: &Vec3, q2: &Vec3) -> (f64, f64) {
    let (d1, d2) = (q1 - p1, q2 - p2);
    let (a, e, b) = (d1.dot(&d1), d2.dot(&d2), d1.dot(&d2));
    let parallel = a > 1e-18 && e > 1e-18 && a * e - b * b <= 1e-18 * a * e;
    if !parallel {
        return crate::dem::segment::closest_parameters(p1, &d1, p2, &d2);
    }
    let s = 0.5;
    let t = (b * s + d2.dot(&(p1 - p2))) / e;
    if t < 0.0 {
        (((-d1.dot(&(p1 - p2))) / a).clamp(0.0, 1.0), 0.0)
    } else if t > 1.0 {
        (((b - d1.dot(&(p1 - p2))) / a).clamp(0.0, 1.0), 1.0)
    } else {
        (s, t)
    }
}

fn point_on(c: &Capsule, t: f64) -> Vec3 {
    c.a() + (c.b() - c.a()) * t
}

/// Parameter of the projection of `p` on the capsule's axis.
pub fn axis_parameter(c: &Capsule, p: &Vec3) -> f64 {
    let d = c.b() - c.a();
    let l2 = d.norm_squared();
    if l2 <= 0.0 {
        0.0
    } else {
        ((p - c.a()).dot(&d) / l2).clamp(0.0, 1.0)
    }
}

/// The capsule a contact point belongs to: the one whose surface is nearest.
pub fn nearest_capsule(capsules: &[Capsule], p: &Vec3) -> usize {
    (0..capsules.len())
        .min_by(|&i, &j| capsules[i].sdf(p).total_cmp(&capsules[j].sdf(p)))
        .unwrap_or(0)
}

struct Builder {
    nodes: Vec<Vec3>,
    tol: f64,
    /// Per capsule: (t, node) attachments.
    on: Vec<Vec<(f64, usize)>>,
}

impl Builder {
    fn node(&mut self, p: Vec3) -> usize {
        if let Some(k) = self.nodes.iter().position(|q| (q - p).norm() <= self.tol) {
            return k;
        }
        self.nodes.push(p);
        self.nodes.len() - 1
    }
    fn attach(&mut self, capsules: &[Capsule], c: usize, t: f64) -> usize {
        let k = self.node(point_on(&capsules[c], t));
        self.on[c].push((t, k));
        k
    }
}

/// Builds and solves the frame of `capsules` (mm) under `loads` (mm, N), free (inertia relief).
pub fn solve(
    capsules: &[Capsule],
    loads: &[ContactLoad],
    youngs_mpa: f64,
    poisson: f64,
) -> Result<Frame> {
    solve_with(capsules, loads, youngs_mpa, poisson, None)
}

/// [`solve`], or with the axis point of `capsules[c]` at fraction `t` clamped (`clamp =
/// Some((c, t))`, no inertia relief: a cantilever).
pub fn solve_with(
    capsules: &[Capsule],
    loads: &[ContactLoad],
    youngs_mpa: f64,
    poisson: f64,
    clamp: Option<(usize, f64)>,
) -> Result<Frame> {
    if capsules.is_empty() {
        return Err(Error::input(
            "particle",
            "has no capsules",
            "give at least one capsule",
        ));
    }
    let rmax = capsules.iter().map(|c| c.radius_mm).fold(0.0, f64::max);
    let mut b = Builder {
        nodes: Vec::new(),
        tol: 1e-6 * rmax,
        on: vec![Vec::new(); capsules.len()],
    };
    for i in 0..capsules.len() {
        b.attach(capsules, i, 0.0);
        b.attach(capsules, i, 1.0);
    }
    let sec = |r: f64| Section {
        radius_mm: r,
        youngs_mpa,
        poisson,
    };
    let mut links: Vec<(usize, usize, f64)> = Vec::new();
    for i in 0..capsules.len() {
        for j in i + 1..capsules.len() {
            let (ci, cj) = (&capsules[i], &capsules[j]);
            let (s, t) = closest_parameters(&ci.a(), &ci.b(), &cj.a(), &cj.b());
            let (pi, pj) = (point_on(ci, s), point_on(cj, t));
            let d = (pi - pj).norm();
            if d <= b.tol {
                let k = b.node((pi + pj) / 2.0);
                b.on[i].push((s, k));
                b.on[j].push((t, k));
            } else if d < ci.radius_mm + cj.radius_mm {
                let ki = b.attach(capsules, i, s);
                let kj = b.attach(capsules, j, t);
                links.push((ki, kj, ci.radius_mm.max(cj.radius_mm)));
            }
        }
    }
    let clamp_node = clamp.map(|(c, t)| b.attach(capsules, c, t));
    let mut applied: Vec<(usize, Vec3, Vec3)> = Vec::new();
    for l in loads {
        let p = l.point();
        let c = nearest_capsule(capsules, &p);
        let t = axis_parameter(&capsules[c], &p);
        let k = b.attach(capsules, c, t);
        let f = l.force();
        applied.push((k, f, (p - b.nodes[k]).cross(&f)));
    }
    let mut elements = Vec::new();
    for (c, cap) in capsules.iter().enumerate() {
        let mut on = b.on[c].clone();
        on.sort_by(|x, y| x.0.total_cmp(&y.0));
        on.dedup_by(|x, y| x.1 == y.1);
        for w in on.windows(2) {
            let (pa, pb) = (b.nodes[w[0].1], b.nodes[w[1].1]);
            let l = (pb - pa).norm();
            if l <= b.tol {
                continue;
            }
            elements.push(Element {
                nodes: [w[0].1, w[1].1],
                capsule: Some(c),
                t: [w[0].0, w[1].0],
                section: sec(cap.radius_mm),
                rot: beam::local_axes(&pa, &pb),
                length_mm: l,
            });
        }
    }
    for (ki, kj, r) in links {
        let (pa, pb) = (b.nodes[ki], b.nodes[kj]);
        let mut s = sec(r);
        s.youngs_mpa *= RIGID_LINK_FACTOR;
        elements.push(Element {
            nodes: [ki, kj],
            capsule: None,
            t: [0.0, 0.0],
            section: s,
            rot: beam::local_axes(&pa, &pb),
            length_mm: (pb - pa).norm(),
        });
    }
    let nodes = b.nodes;
    check_connected(nodes.len(), &elements)?;
    solve_frame(nodes, elements, &applied, clamp_node)
}

fn check_connected(n: usize, elements: &[Element]) -> Result<()> {
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for e in elements {
        let (a, b) = (root(&mut parent, e.nodes[0]), root(&mut parent, e.nodes[1]));
        parent[a] = b;
    }
    let r0 = root(&mut parent, 0);
    if (0..n).any(|i| root(&mut parent, i) != r0) {
        return Err(Error::input(
            "particle",
            "its capsules do not form one connected body (some do not overlap the others)",
            "make every capsule overlap the rest of the particle",
        ));
    }
    Ok(())
}

fn solve_frame(
    nodes: Vec<Vec3>,
    elements: Vec<Element>,
    applied: &[(usize, Vec3, Vec3)],
    clamp: Option<usize>,
) -> Result<Frame> {
    let n = nodes.len();
    // Lumped masses (volume, mm³; density cancels) and rotary inertias of the beam halves.
    let mut mass = vec![0.0; n];
    let mut rotary = vec![Matrix3::<f64>::zeros(); n];
    for e in elements.iter().filter(|e| e.capsule.is_some()) {
        let half = 0.5 * e.section.area_mm2() * e.length_mm;
        let (r, l) = (e.section.radius_mm, 0.5 * e.length_mm);
        let t: Vec3 = e.rot.row(0).transpose();
        let tt = t * t.transpose();
        let i = (Matrix3::identity() - tt) * (r * r / 4.0 + l * l / 12.0) + tt * (r * r / 2.0);
        for &k in &e.nodes {
            mass[k] += half;
            rotary[k] += i * half;
        }
    }
    if mass.iter().sum::<f64>() <= 0.0 {
        // A lone zero-length capsule is a sphere: the sphere model handles it.
        return Err(Error::Internal(
            "frame model of a particle without beams".into(),
        ));
    }
    let total: f64 = mass.iter().sum();
    let centre = nodes.iter().zip(&mass).map(|(p, m)| p * *m).sum::<Vec3>() / total;
    let (mut rf, mut rm) = (Vec3::zeros(), Vec3::zeros());
    for (k, f, m) in applied {
        rf += f;
        rm += (nodes[*k] - centre).cross(f) + m;
    }
    let mut j = Matrix3::<f64>::zeros();
    for k in 0..n {
        let r = nodes[k] - centre;
        j += (Matrix3::identity() * r.norm_squared() - r * r.transpose()) * mass[k] + rotary[k];
    }
    let relief = clamp.is_none();
    let alpha = j.try_inverse().unwrap_or_else(Matrix3::zeros) * rm;
    let acc = rf / total;
    let ndof = 6 * n;
    let mut f = DVector::<f64>::zeros(ndof);
    for (k, fk, mk) in applied {
        for a in 0..3 {
            f[6 * k + a] += fk[a];
            f[6 * k + 3 + a] += mk[a];
        }
    }
    for k in (0..n).filter(|_| relief) {
        let r = nodes[k] - centre;
        let fk = -(acc + alpha.cross(&r)) * mass[k];
        let mk = -(rotary[k] * alpha);
        for a in 0..3 {
            f[6 * k + a] += fk[a];
            f[6 * k + 3 + a] += mk[a];
        }
    }
    let mut kg = DMatrix::<f64>::zeros(ndof, ndof);
    for e in &elements {
        let t = beam::transformation(&e.rot);
        let ke = t.transpose() * beam::local_stiffness(&e.section, e.length_mm) * t;
        let dofs: Vec<usize> = (0..12).map(|i| 6 * e.nodes[i / 6] + i % 6).collect();
        for r in 0..12 {
            for c in 0..12 {
                kg[(dofs[r], dofs[c])] += ke[(r, c)];
            }
        }
    }
    // Clamp one node (node 0 of a relieved, balanced frame): drop its six DOFs.
    let held = clamp.unwrap_or(0);
    let free: Vec<usize> = (0..ndof).filter(|d| d / 6 != held).collect();
    let kf = kg.select_rows(&free).select_columns(&free);
    let ff = f.select_rows(&free);
    let chol = kf.cholesky().ok_or_else(|| {
        Error::numerical(
            "frame model",
            "the frame stiffness is singular (a mechanism)",
            "check that the capsules are joined",
        )
    })?;
    let uf = chol.solve(&ff);
    let mut u = DVector::<f64>::zeros(ndof);
    for (i, &d) in free.iter().enumerate() {
        u[d] = uf[i];
    }
    let reaction = &kg * &u - &f;
    let clamp_reaction = (0..3)
        .map(|a| reaction[6 * held + a].abs())
        .fold(0.0, f64::max);
    let resultants = elements
        .iter()
        .map(|e| {
            let t = beam::transformation(&e.rot);
            let mut ue = Vec12::zeros();
            for i in 0..12 {
                ue[i] = u[6 * e.nodes[i / 6] + i % 6];
            }
            let fl = beam::local_stiffness(&e.section, e.length_mm) * (t * ue);
            beam::end_resultants(&fl)
        })
        .collect();
    Ok(Frame {
        nodes_mm: nodes,
        elements,
        resultants,
        residual_force_n: rf,
        residual_moment_n_mm: rm,
        centre_mm: centre,
        clamp_reaction_n: clamp_reaction,
    })
}
