//! One module per subcommand: its arguments and how its result is printed.

/// `println!` for results on stdout that does not panic when the reader has gone
/// (`aggfab shape ... | head -1`): a closed pipe means the reader has what it wanted.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

pub mod compensate;
pub mod flow;
pub mod lammps;
pub mod pack;
pub mod progress;
pub mod run;
pub mod shape;
pub mod shape_args;
pub mod slice;
pub mod strength;
pub mod thermal;
pub mod thermal_fit;
pub mod thermal_part;
pub mod validate;

use aggfab::Result;
use serde::Serialize;

/// clap value parser for any aggfab type parsed by `FromStr` with aggfab's error (shape kinds,
/// scenes, fidelities, resolutions, integrators): the error's own text becomes clap's message.
pub fn parse_arg<T: std::str::FromStr<Err = aggfab::Error>>(
    s: &str,
) -> std::result::Result<T, String> {
    s.parse().map_err(|e: aggfab::Error| e.to_string())
}

/// The help of every `--fidelity` flag: the same three words everywhere, one story.
pub const FIDELITY_HELP: &str = "Speed/accuracy preset, the same words on every subcommand: \
fast (screening: coarser steps, smaller beds), standard (SPEC's accuracy rules at a fraction of the cost), \
paper (the study's set-up as SPEC gives it). Each command's default is the one its job needs: \
pack reproduces a scene (paper), validate and flow judge a design (standard), run's default scene screens (fast)";

/// Prints one JSON object on stdout. A closed pipe (`aggfab ... --json | head`) is not an
/// error: the reader has what it wanted.
pub fn print_json<T: Serialize>(value: &T) -> Result<()> {
    use std::io::Write;
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| aggfab::Error::Internal(format!("JSON encoding failed: {e}")))?;
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}").and_then(|_| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(aggfab::Error::Internal(
            format!("writing to stdout failed: {e}"),
        )),
        _ => Ok(()),
    }
}
