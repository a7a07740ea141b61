//! Developer probe: resumes a compression checkpoint and prints where its staged release is
//! (layers released, when, how far lowered, and the simulated time).
//!
//! cargo run --release --example release_probe -- run.ckpt
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let ck = aggfab::dem::checkpoint::read(std::path::Path::new(&a[1])).unwrap();
    let run = aggfab::dem::scene::SceneRun::from_checkpoint(ck).unwrap();
    let r = &run.state.release;
    println!(
        "t = {:.4} s, step {}, {} bodies, {} layers released ({} after t = 0), last lowered {:.4} m",
        run.sim.time_s(),
        run.sim.steps(),
        run.sim.n_bodies(),
        r.layers(),
        r.staged_layers(),
        r.last_lowered_m
    );
    let mut last = -1.0;
    for (k, t) in r.release_s.iter().enumerate() {
        if *t != last {
            println!("layer {} released at t = {t:.5} s", k + 1);
            last = *t;
        }
    }
}
