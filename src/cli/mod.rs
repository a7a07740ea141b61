//! One module per subcommand: its arguments and how its result is printed.

pub mod compensate;
pub mod pack;
pub mod run;
pub mod shape;
pub mod slice;
pub mod thermal;
pub mod validate;

use aggfab::Result;
use serde::Serialize;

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
