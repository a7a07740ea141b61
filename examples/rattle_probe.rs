//! Developer probe: resumes a DEM checkpoint, runs SKIP steps, then finds the body whose
//! half-step velocity flips most from one step to the next and prints its contacts for a few
//! steps (a step-to-step oscillation hides from the kinetic energy of the mean velocity).
//!
//! cargo run --release --example rattle_probe -- run.ckpt SKIP [STEPS]
use aggfab::dem::scene::{RunOptions, SceneRun};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let ck = aggfab::dem::checkpoint::read(std::path::Path::new(&a[1])).unwrap();
    let skip: u64 = a[2].parse().unwrap();
    let steps: u64 = a.get(3).map_or(4, |s| s.parse().unwrap());
    let mut run = SceneRun::from_checkpoint(ck).unwrap();
    let mut opts = RunOptions::default();
    run.run(&mut opts, Some(skip)).unwrap();
    let n = run.sim.n_bodies();
    let vh = |run: &SceneRun| -> Vec<_> { (0..n).map(|i| run.sim.body_state(i).v_half).collect() };
    let v0 = vh(&run);
    run.run(&mut opts, Some(1)).unwrap();
    let v1 = vh(&run);
    let mut flips: Vec<(f64, usize)> = (0..n).map(|i| ((v1[i] - v0[i]).norm(), i)).collect();
    flips.sort_by(|x, y| y.0.partial_cmp(&x.0).unwrap());
    println!(
        "phase {:?} t {:.5} dt {:.3e}",
        run.state.phase,
        run.sim.time_s(),
        run.sim.params.dt_s
    );
    println!("top flips (|dv_half| m/s, body): {:?}", &flips[..8]);
    let b = flips[0].1 as u32;
    let m = run.sim.mass(b as usize);
    for _ in 0..steps {
        let bs = run.sim.body_state(b as usize);
        println!(
            "step {} x {:?} v_half {:?} L {:?} (m {m:.3e})",
            run.sim.steps(),
            run.sim.position(b as usize).as_slice(),
            bs.v_half.as_slice(),
            bs.l.as_slice()
        );
        for c in run.sim.contacts() {
            if c.body_i == b || c.body_j == Some(b) {
                println!(
                    "   i {} j {:?} wall {:?} fn {:.3} ft {:?} |ft| {:.3} overlap/dp? {:.3e} n {:?} p {:?}",
                    c.body_i,
                    c.body_j,
                    c.wall,
                    c.fn_n,
                    c.ft_n.as_slice(),
                    c.ft_n.norm(),
                    c.overlap_m,
                    c.normal.as_slice(),
                    c.point_m.as_slice()
                );
            }
        }
        run.run(&mut opts, Some(1)).unwrap();
    }
}
