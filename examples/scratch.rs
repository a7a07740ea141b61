use aggfab::pipeline::*;
fn main() {
    let scene = Scene::parse(
        "goals = [\"gcode\", \"stl\"]\n[part]\nshape = \"tetrahedron\"\n",
        "x",
        None,
    )
    .unwrap();
    let opts = RunOptions {
        out_dir: "/tmp/runtest".into(),
        force: false,
        fidelity: None,
        progress: true,
    };
    let s = run_scene(&scene, &opts).unwrap();
    println!("{}", serde_json::to_string_pretty(&s).unwrap());
    let s = run_scene(&scene, &opts).unwrap();
    println!("run {:?} reused {:?}", s.stages_run, s.stages_reused);
}
