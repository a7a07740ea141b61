//! LAMMPS's output files of a deck run, parsed: the `write_dump`/`dump local` tables, the
//! `final_scene.txt` key–value file and the loop time of `log.lammps`. Every error names the
//! file and says to run the deck to its end.

use super::deck::MANIFEST_VERSION;
use crate::error::{Error, Result};
use std::collections::HashMap;
use std::path::Path;

pub(super) fn bad(path: &Path, problem: impl Into<String>) -> Error {
    Error::input(
        path.display().to_string(),
        problem,
        "run the deck to its end in this directory (mpirun -np 2 lmp -in in.aggfab -log log.lammps), then read it back",
    )
}

pub(super) fn read(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            bad(path, "missing")
        } else {
            Error::unreadable(path, &e)
        }
    })
}

/// A LAMMPS text dump: the column names and the rows of one snapshot.
pub(super) struct Dump {
    pub(super) columns: Vec<String>,
    pub(super) rows: Vec<Vec<f64>>,
}

impl Dump {
    /// Index of column `name` (an error naming the file when it is missing).
    pub(super) fn col(&self, path: &Path, name: &str) -> Result<usize> {
        self.columns
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| bad(path, format!("has no column {name}")))
    }
}

/// Parses a `dump custom` (count item `NUMBER OF ATOMS`, rows `ATOMS`) or a `dump local`
/// (`NUMBER OF ENTRIES`, `ENTRIES`) snapshot. The last snapshot in the file is used.
pub(super) fn parse_dump(
    path: &Path,
    text: &str,
    count_item: &str,
    rows_item: &str,
) -> Result<Dump> {
    let lines: Vec<&str> = text.lines().collect();
    let start = lines
        .iter()
        .rposition(|l| l.trim() == "ITEM: TIMESTEP")
        .ok_or_else(|| bad(path, "is not a LAMMPS dump (no ITEM: TIMESTEP)"))?;
    let mut i = start;
    let mut count: Option<usize> = None;
    while i < lines.len() {
        let l = lines[i].trim();
        if l == format!("ITEM: {count_item}") {
            let v = lines.get(i + 1).map(|s| s.trim()).unwrap_or("");
            count = Some(
                v.parse()
                    .map_err(|_| bad(path, format!("bad {count_item} line '{v}'")))?,
            );
        }
        if let Some(rest) = l.strip_prefix(&format!("ITEM: {rows_item}")) {
            let n = count.ok_or_else(|| bad(path, format!("no {count_item} before the rows")))?;
            let columns: Vec<String> = rest.split_whitespace().map(String::from).collect();
            let mut rows = Vec::with_capacity(n);
            for (k, line) in lines[i + 1..].iter().enumerate() {
                if rows.len() == n {
                    break;
                }
                let vals: Vec<f64> = line
                    .split_whitespace()
                    .map(|t| t.parse::<f64>())
                    .collect::<std::result::Result<_, _>>()
                    .map_err(|_| bad(path, format!("line {}: not numbers", i + 2 + k)))?;
                if vals.len() != columns.len() || vals.iter().any(|v| !v.is_finite()) {
                    return Err(bad(
                        path,
                        format!(
                            "line {}: expected {} finite numbers, found '{}'",
                            i + 2 + k,
                            columns.len(),
                            line.trim()
                        ),
                    ));
                }
                rows.push(vals);
            }
            if rows.len() != n {
                return Err(bad(path, format!("truncated: {} of {n} rows", rows.len())));
            }
            return Ok(Dump { columns, rows });
        }
        i += 1;
    }
    Err(bad(path, format!("no ITEM: {rows_item} section")))
}

/// `key value` lines of `final_scene.txt`.
pub(super) fn parse_scene(path: &Path, text: &str) -> Result<HashMap<String, String>> {
    let mut lines = text.lines();
    let head = lines.next().unwrap_or("");
    if head.trim() != format!("aggfab-lammps-final {MANIFEST_VERSION}") {
        return Err(bad(path, format!("unexpected first line '{head}'")));
    }
    let mut m = HashMap::new();
    for l in lines {
        if let Some((k, v)) = l.trim().split_once(' ') {
            m.insert(k.to_string(), v.trim().to_string());
        }
    }
    for k in [
        "step",
        "time_s",
        "atoms",
        "floor_force_n",
        "piston_z_m",
        "piston_force_n",
        "settled",
    ] {
        if !m.contains_key(k) {
            return Err(bad(path, format!("no '{k}' line")));
        }
    }
    Ok(m)
}

pub(super) fn num(path: &Path, m: &HashMap<String, String>, k: &str) -> Result<f64> {
    let v = &m[k];
    v.parse::<f64>()
        .ok()
        .filter(|x| x.is_finite())
        .ok_or_else(|| bad(path, format!("'{k}' is '{v}', not a finite number")))
}

/// Sum of T over the "Loop time of T on P procs ..." lines of a LAMMPS log, and the P of the
/// last (LAMMPS 2021 has no thermo keyword for the rank count, so the log is where it is).
pub(super) fn loop_time_s(text: &str) -> (f64, usize) {
    let mut total = 0.0;
    let mut ranks = 0;
    for r in text.lines().filter_map(|l| l.strip_prefix("Loop time of ")) {
        let w: Vec<&str> = r.split_whitespace().collect();
        if let Some(t) = w.first().and_then(|t| t.parse::<f64>().ok()) {
            total += t;
        }
        if let (Some(&"on"), Some(p)) = (w.get(1), w.get(2).and_then(|p| p.parse().ok())) {
            ranks = p;
        }
    }
    (total, ranks)
}
