//! The sphere–sphere pair kernel, four pairs at a time (x86-64 AVX, detected at run time).
//!
//! Why: on a settled sphere bed ~60 % of the listed pairs touch, in no order a branch
//! predictor can learn, and each touching pair is one long dependent chain (√ of the distance,
//! the division for the normal, the spring's turn, the Coulomb cap). One pair at a time, the
//! scalar kernel waited for that chain (perf on the settled-bed bench: the instructions after
//! the distance's `sqrtsd` and the normal's `divsd` held ~20 % of the pair pass's samples; this
//! VM has no counters to count the mispredicted branches as well). Four independent pairs in
//! the lanes of one register have no branches (masks instead) and overlap their chains.
//!
//! Every lane does the operations of the scalar kernel ([`super::pairs::contact_geometry`],
//! [`super::pairs::pair_force`], [`crate::dem::law::tangential_force`]) in the same order,
//! with the same association (nalgebra's `dot` is `(x·x + y·y) + z·z`, its cross product
//! `a.y·b.z − a.z·b.y`, …), correctly rounded `sqrt` and `div`, and no fused multiply-add: the
//! result is bit-identical to the scalar path (the tests below, and tests/it/dem_physics.rs on a
//! whole pile), so
//! the kernel is a speed choice only. It covers the case every study sphere scene runs: every
//! body one sphere, tangential springs and rotation on; with sleeping on it takes the groups
//! of four in which nobody sleeps ([`fits`]), and the scalar path the rest.

use super::Kin;
use super::pairs::{PairOut, PhysicalContact};
use crate::dem::Vec3;
use crate::dem::law::LawCoefficients;
use crate::dem::neighbor::CapsuleWorld;

/// True when this CPU runs the four-lane kernel.
pub(crate) fn available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether four pairs can go through the kernel: all spheres, nobody asleep.
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
#[inline(always)]
pub(crate) fn fits(pc4: &[(u32, u32)], caps: &[CapsuleWorld], kin: &[Kin]) -> bool {
    pc4.iter().all(|&(i, j)| {
        let (ci, cj) = (&caps[i as usize], &caps[j as usize]);
        ci.point && cj.point && !kin[ci.body as usize].asleep && !kin[cj.body as usize].asleep
    })
}

/// Evaluates sphere pairs (tangential springs and rotation on) four at a time from the start
/// of `pc`, for as long as a whole group of four passes [`fits`]: writes their slots and
/// springs as the scalar kernel does and reports each touching pair to `on`, in list order, as
/// [`super::pairs::eval_pairs`] does (`first`: the list index of `pc[0]` in the caller's run).
/// Returns how many pairs it did (a multiple of 4; 0 when the first group does not fit or
/// fewer than 4 are left).
///
/// # Safety
/// Only on a CPU with AVX ([`available`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn sphere_pairs_x4(
    pc: &[(u32, u32)],
    oc: &mut [PairOut],
    hc: &mut [Vec3],
    caps: &[CapsuleWorld],
    kin: &[Kin],
    coef: &LawCoefficients,
    dt: f64,
    first: usize,
    on: &mut impl FnMut(PhysicalContact),
) -> usize {
    use crate::dem::segment::SegmentContact;
    use std::arch::x86_64::*;
    let add = |a, b| _mm256_add_pd(a, b);
    let sub = |a, b| _mm256_sub_pd(a, b);
    let mul = |a, b| _mm256_mul_pd(a, b);
    let div = |a, b| _mm256_div_pd(a, b);
    let splat = |v: f64| _mm256_set1_pd(v);
    let sign = splat(-0.0);
    let neg = |a| _mm256_xor_pd(a, sign);
    // nalgebra's dot: (x·x + y·y) + z·z.
    let dot = |a: [__m256d; 3], b: [__m256d; 3]| {
        add(add(mul(a[0], b[0]), mul(a[1], b[1])), mul(a[2], b[2]))
    };
    let cross = |a: [__m256d; 3], b: [__m256d; 3]| {
        [
            sub(mul(a[1], b[2]), mul(a[2], b[1])),
            sub(mul(a[2], b[0]), mul(a[0], b[2])),
            sub(mul(a[0], b[1]), mul(a[1], b[0])),
        ]
    };
    let zero = _mm256_setzero_pd();
    let same = |a, b| _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_EQ_OQ>(a, b)) == 0xf;
    let store = |v| {
        let mut a = [0.0f64; 4];
        // SAFETY: `a` holds four f64.
        unsafe { _mm256_storeu_pd(a.as_mut_ptr(), v) };
        a
    };
    // √m_ij of the last group: the same masses give the same bits, so a bed of equal masses
    // (or a run of them) pays one division and one root per group only when they change.
    let (mut memo_mi, mut memo_mj, mut memo_sqm) = (splat(f64::NAN), splat(f64::NAN), zero);
    let mut done = 0;
    while done + 4 <= pc.len() && fits(&pc[done..done + 4], caps, kin) {
        let pc4 = &pc[done..done + 4];
        let ci: [&CapsuleWorld; 4] = std::array::from_fn(|l| &caps[pc4[l].0 as usize]);
        let cj: [&CapsuleWorld; 4] = std::array::from_fn(|l| &caps[pc4[l].1 as usize]);
        let ki: [&Kin; 4] = std::array::from_fn(|l| &kin[ci[l].body as usize]);
        let kj: [&Kin; 4] = std::array::from_fn(|l| &kin[cj[l].body as usize]);
        // Lane l of a register holds pair l.
        macro_rules! lanes {
            (|$l:ident| $e:expr) => {{
                let f = |$l: usize| -> f64 { $e };
                _mm256_set_pd(f(3), f(2), f(1), f(0))
            }};
        }
        // The x, y, z registers of a vector field of the four pairs.
        macro_rules! lanes3 {
            (|$l:ident| $e:expr) => {
                [lanes!(|$l| $e.x), lanes!(|$l| $e.y), lanes!(|$l| $e.z)]
            };
        }
        let rad_i = lanes!(|l| ci[l].radius);
        let rad_j = lanes!(|l| cj[l].radius);
        let reach = add(rad_i, rad_j);
        let ai = lanes3!(|l| ci[l].a);
        let aj = lanes3!(|l| cj[l].a);
        let d = [sub(aj[0], ai[0]), sub(aj[1], ai[1]), sub(aj[2], ai[2])];
        // norm_squared is 0 + dot, the same bits for a sum of squares.
        let d2 = dot(d, d);
        // The scalar kernel leaves when d2 >= reach² (so a NaN goes on, as here).
        let touching = _mm256_cmp_pd::<_CMP_NGE_UQ>(d2, mul(reach, reach));
        let mask = _mm256_movemask_pd(touching) as u32;
        let (oc4, hc4) = (&mut oc[done..done + 4], &mut hc[done..done + 4]);
        if mask == 0 {
            for l in 0..4 {
                oc4[l] = PairOut::default();
                hc4[l] = Vec3::zeros();
            }
            done += 4;
            continue;
        }
        let dist = _mm256_sqrt_pd(d2);
        let apart = _mm256_cmp_pd::<_CMP_GT_OQ>(dist, zero);
        // normal = d / dist, or +z for coincident centres.
        let n = [
            _mm256_blendv_pd(zero, div(d[0], dist), apart),
            _mm256_blendv_pd(zero, div(d[1], dist), apart),
            _mm256_blendv_pd(splat(1.0), div(d[2], dist), apart),
        ];
        let half = splat(0.5);
        let point = [
            mul(add(ai[0], aj[0]), half),
            mul(add(ai[1], aj[1]), half),
            mul(add(ai[2], aj[2]), half),
        ];
        let delta = sub(reach, dist);
        let xi = lanes3!(|l| ki[l].x);
        let ri = [
            sub(point[0], xi[0]),
            sub(point[1], xi[1]),
            sub(point[2], xi[2]),
        ];
        let xj = lanes3!(|l| kj[l].x);
        let rj = [
            sub(point[0], xj[0]),
            sub(point[1], xj[1]),
            sub(point[2], xj[2]),
        ];
        let vi = lanes3!(|l| ki[l].v);
        let vj = lanes3!(|l| kj[l].v);
        let wi = lanes3!(|l| ki[l].w);
        let wj = lanes3!(|l| kj[l].w);
        // vrel = (vj + wj × rj) − (vi + wi × ri)
        let wrj = cross(wj, rj);
        let wri = cross(wi, ri);
        let vrel = [
            sub(add(vj[0], wrj[0]), add(vi[0], wri[0])),
            sub(add(vj[1], wrj[1]), add(vi[1], wri[1])),
            sub(add(vj[2], wrj[2]), add(vi[2], wri[2])),
        ];
        let vn = dot(vrel, n);
        let mi = lanes!(|l| ki[l].m);
        let mj = lanes!(|l| kj[l].m);
        if !(same(mi, memo_mi) && same(mj, memo_mj)) {
            memo_sqm = _mm256_sqrt_pd(div(mul(mi, mj), add(mi, mj)));
            (memo_mi, memo_mj) = (mi, mj);
        }
        let sqm = memo_sqm;
        let kn_half = splat(coef.kn_half);
        // (kn/2·δ − (cn·√m)·vn).max(0): max_pd gives its second operand for a NaN, as f64::max.
        let fnorm = _mm256_max_pd(
            sub(mul(kn_half, delta), mul(mul(splat(coef.cn), sqm), vn)),
            zero,
        );
        let mut f = [mul(n[0], fnorm), mul(n[1], fnorm), mul(n[2], fnorm)];
        let mut elastic = mul(mul(splat(0.5 * coef.kn_half), delta), delta);

        // The tangential spring (law::tangential_force).
        let vt = [
            sub(vrel[0], mul(n[0], vn)),
            sub(vrel[1], mul(n[1], vn)),
            sub(vrel[2], mul(n[2], vn)),
        ];
        let cap = mul(splat(coef.mu * coef.kn_half), delta);
        let ct_sqm = mul(splat(coef.ct), sqm);
        let h0 = lanes3!(|l| hc4[l]);
        let hn = dot(h0, n);
        // Turned into the tangent plane (keeping its length) where h·n != 0 (NaN included).
        let turn = _mm256_cmp_pd::<_CMP_NEQ_UQ>(hn, zero);
        let mut h = h0;
        if _mm256_movemask_pd(turn) != 0 {
            let old = dot(h0, h0);
            let hp = [
                sub(h0[0], mul(n[0], hn)),
                sub(h0[1], mul(n[1], hn)),
                sub(h0[2], mul(n[2], hn)),
            ];
            let new = dot(hp, hp);
            let grow = _mm256_cmp_pd::<_CMP_GT_OQ>(new, zero);
            let s = _mm256_sqrt_pd(div(old, new));
            for c in 0..3 {
                let turned = _mm256_blendv_pd(hp[c], mul(hp[c], s), grow);
                h[c] = _mm256_blendv_pd(h0[c], turned, turn);
            }
        }
        let kt_half = splat(coef.kt_half);
        let mut ft = [zero; 3];
        for c in 0..3 {
            h[c] = add(h[c], mul(vt[c], splat(dt)));
            ft[c] = neg(add(mul(h[c], kt_half), mul(vt[c], ct_sqm)));
        }
        let fm2 = dot(ft, ft);
        let slide = _mm256_cmp_pd::<_CMP_GT_OQ>(fm2, mul(cap, cap));
        // Only lanes that touch and slide need the cap's root and divisions.
        if _mm256_movemask_pd(_mm256_and_pd(slide, touching)) != 0 {
            let k = div(cap, _mm256_sqrt_pd(fm2));
            for c in 0..3 {
                let capped = mul(ft[c], k);
                if coef.kt_half > 0.0 {
                    let back = div(neg(add(capped, mul(vt[c], ct_sqm))), kt_half);
                    h[c] = _mm256_blendv_pd(h[c], back, slide);
                }
                ft[c] = _mm256_blendv_pd(ft[c], capped, slide);
            }
        }
        for c in 0..3 {
            f[c] = add(f[c], ft[c]);
        }
        elastic = add(elastic, mul(splat(0.5 * coef.kt_half), dot(h, h)));

        let nf = [neg(f[0]), neg(f[1]), neg(f[2])];
        let ti = cross(ri, nf);
        let tj = cross(rj, f);
        let ratio = div(delta, mul(splat(2.0), _mm256_min_pd(rad_i, rad_j)));

        // Out of the registers; the lanes that do not touch get zeros (+0.0, as the default).
        let keep = |v| _mm256_and_pd(v, touching);
        let v3 = |v: [__m256d; 3]| [store(keep(v[0])), store(keep(v[1])), store(keep(v[2]))];
        let (fo, tio, tjo, ho) = (v3(f), v3(ti), v3(tj), v3(h));
        let (no, po) = (v3(n), v3(point));
        let (dist_o, ratio_o, el_o) = (store(dist), store(ratio), store(elastic));
        for l in 0..4 {
            let force = Vec3::new(fo[0][l], fo[1][l], fo[2][l]);
            oc4[l] = PairOut {
                f: force,
                ti: Vec3::new(tio[0][l], tio[1][l], tio[2][l]),
                tj: Vec3::new(tjo[0][l], tjo[1][l], tjo[2][l]),
            };
            hc4[l] = Vec3::new(ho[0][l], ho[1][l], ho[2][l]);
            if mask & (1 << l) != 0 {
                on(PhysicalContact {
                    pair: first + done + l,
                    geometry: SegmentContact {
                        distance: dist_o[l],
                        normal: Vec3::new(no[0][l], no[1][l], no[2][l]),
                        point: Vec3::new(po[0][l], po[1][l], po[2][l]),
                        parallel: false,
                    },
                    ratio: ratio_o[l],
                    elastic: el_o[l],
                    force,
                });
            }
        }
        done += 4;
    }
    done
}

#[cfg(test)]
mod tests {
    use super::super::pairs::{GroupScratch, PhysicalContact, eval_pairs};
    use super::*;
    use crate::dem::law::ContactLaw;

    /// Both kernels on the same pairs: slots, springs and reported contacts, as bits.
    fn run_both(
        pc: &[(u32, u32)],
        caps: &[CapsuleWorld],
        kin: &[Kin],
        hist: &[Vec3],
        law: &ContactLaw,
    ) -> [(Vec<u64>, usize); 2] {
        // Each result: every bit pattern, and how many of them the reported contacts gave.
        let coef = LawCoefficients::new(law);
        let dt = 1e-5;
        [false, true].map(|lanes| {
            let mut oc = vec![PairOut::default(); pc.len()];
            let mut hc = hist.to_vec();
            let mut seen: Vec<u64> = Vec::new();
            let mut on = |p: PhysicalContact| {
                seen.push(p.pair as u64);
                for v in [p.ratio, p.elastic, p.geometry.distance] {
                    seen.push(v.to_bits());
                }
                for v in p.geometry.normal.iter().chain(p.geometry.point.iter()) {
                    seen.push(v.to_bits());
                }
                for v in p.force.iter() {
                    seen.push(v.to_bits());
                }
            };
            let mut scratch = GroupScratch::default();
            eval_pairs::<true, true, true>(
                pc,
                &mut oc,
                &mut hc,
                &mut [],
                &mut [],
                &mut [],
                caps,
                &vec![0.0; caps.len()],
                kin,
                &coef,
                dt,
                &mut scratch,
                false,
                lanes,
                &mut on,
            );
            let contact_values = seen.len();
            for o in &oc {
                for v in o.f.iter().chain(o.ti.iter()).chain(o.tj.iter()) {
                    seen.push(v.to_bits());
                }
            }
            for h in &hc {
                seen.extend(h.iter().map(|v| v.to_bits()));
            }
            (seen, contact_values)
        })
    }

    #[test]
    fn lanes_give_the_scalar_kernels_bits_in_every_branch() {
        if !available() {
            eprintln!("no AVX on this CPU: the lane kernel is never used, nothing to compare");
            return;
        }
        // Pairs of spheres in every case the kernel masks: apart, touching, coincident
        // centres (normal +z), a spring to turn, one along the normal (little left after the
        // turn), one that slides past the Coulomb cap, masses and radii that change from group to group.
        let mut state = 7u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let n = 64;
        let mut caps = Vec::new();
        let mut kin = Vec::new();
        for b in 0..n {
            let r = 0.005 * (1.0 + 0.2 * (b % 3) as f64);
            let x = Vec3::new(
                0.004 * (b % 8) as f64,
                0.004 * (b / 8) as f64,
                0.003 * rnd(),
            );
            caps.push(CapsuleWorld {
                a: x,
                b: x,
                radius: r,
                body: b as u32,
                point: true,
            });
            kin.push(Kin {
                x,
                v: Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5),
                w: Vec3::new(50.0 * (rnd() - 0.5), 50.0 * (rnd() - 0.5), 50.0 * rnd()),
                m: 1e-3 * (1.0 + (b / 16) as f64),
                travel_m: 0.0,
                asleep: false,
            });
        }
        // Coincident centres for bodies 1 and 2.
        caps[2].a = caps[1].a;
        caps[2].b = caps[1].a;
        kin[2].x = kin[1].x;
        let mut pc = Vec::new();
        for i in 0..n as u32 {
            for j in i + 1..n as u32 {
                if (i * 7 + j * 3) % 5 != 0 && pc.len() < 401 {
                    pc.push((i, j));
                }
            }
        }
        pc.push((1, 2));
        let hist: Vec<Vec3> = pc
            .iter()
            .enumerate()
            .map(|(p, _)| match p % 5 {
                0 => Vec3::zeros(),
                1 => Vec3::new(1e-4, -2e-4, 5e-5),
                // A long spring: slides.
                2 => Vec3::new(0.3, 0.1, -0.2),
                3 => {
                    let (i, j) = pc[p];
                    (caps[j as usize].a - caps[i as usize].a) * 1e-3
                }
                _ => Vec3::new(-3e-5, 0.0, 1e-5),
            })
            .collect();
        for law in [ContactLaw::SPEC_POUR, ContactLaw::SPEC_COMPRESS] {
            let [(scalar, ns), (lanes, nl)] = run_both(&pc, &caps, &kin, &hist, &law);
            assert!(
                ns > 40,
                "the case must have touching pairs: {ns} contact values"
            );
            assert_eq!(ns, nl, "the kernels report different contacts");
            assert!(
                scalar == lanes,
                "the lane kernel's bits differ from the scalar kernel's"
            );
        }
    }
}
