//! `aggfab run`: carry a design from shape to verdict, running only what the scene's goals need.

use aggfab::Result;
use aggfab::pipeline::{Fidelity, RunOptions, Scene, run_scene};
use clap::Args;
use std::io::IsTerminal;
use std::path::PathBuf;

#[derive(Args)]
#[command(
    after_help = "Without a scene file the embedded default scene runs: the study's printed tetrahedron \
(profiles/scenes/study-tetrahedron.toml) through slicing, the furnace, compensation and a fast packing verdict.\n\
Results are cached by a hash of each stage's inputs in the output directory: a rerun recomputes only the stages \
whose inputs changed (the summary lists stages_run and stages_reused); an interrupted run resumes from the stages it \
finished.\n\
Examples:\n  aggfab run                                   (writes ./aggfab-out/)\n  \
aggfab run profiles/scenes/study-tetrahedron.toml --fidelity standard --out out/\n  \
aggfab run my-scene.toml --force"
)]
pub struct RunArgs {
    /// Scene file (TOML); default: the embedded study scene
    pub scene: Option<PathBuf>,
    /// Output directory (created if missing)
    #[arg(long, default_value = "aggfab-out")]
    pub out: PathBuf,
    /// fast | standard | paper: overrides the scene's fidelity
    #[arg(long, value_parser = super::parse_arg::<Fidelity>)]
    pub fidelity: Option<Fidelity>,
    /// Recompute every stage, ignoring cached results
    #[arg(long)]
    pub force: bool,
}

pub fn run(args: RunArgs) -> Result<()> {
    let scene = match &args.scene {
        Some(p) => Scene::load(p)?,
        None => Scene::default_scene(),
    };
    let opts = RunOptions {
        out_dir: args.out.clone(),
        force: args.force,
        fidelity: args.fidelity,
        observer: std::io::stderr()
            .is_terminal()
            .then(|| std::sync::Arc::new(super::progress::StageLines::new()) as _),
    };
    let summary = run_scene(&scene, &opts)?;
    super::print_json(&summary)
}
