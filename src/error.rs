//! The crate-wide error type.
//!
//! Every failure a user can cause names *what* was wrong (a file, a field, a flag) and *how to
//! fix it*, on one line, so a shell user or a script sees the cause without a backtrace. The CLI
//! maps [`Error::exit_code`] to the process status: 2 for bad input, 1 for internal failure.

use std::path::{Path, PathBuf};

/// Result alias used across aggfab.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Every error aggfab reports.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The user's input (a flag, a file, a field in a file) is wrong. Exit code 2.
    ///
    /// `what` names the place (e.g. `--ar`, `tetra.stl`, `profile.toml: layer_height_mm`),
    /// `problem` says what is wrong with it, `fix` says what to do instead.
    #[error("{what}: {problem}; fix: {fix}")]
    Input {
        what: String,
        problem: String,
        fix: String,
    },
    /// A numerical run failed in a way the user can cure by changing parameters (a DEM blow-up,
    /// an integrator that cannot meet its tolerance). Exit code 2: the input asked for it.
    #[error("{what}: {problem}; fix: {fix}")]
    Numerical {
        what: String,
        problem: String,
        fix: String,
    },
    /// Writing an output failed (disk full, permission). Exit code 1.
    #[error("{path}: could not {action}: {source}")]
    Io {
        path: PathBuf,
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
    /// A bug or an impossible state inside aggfab. Exit code 1.
    #[error("internal error: {0} (please report it with the command that caused it)")]
    Internal(String),
}

impl Error {
    /// Bad user input: names the place, the problem and the fix.
    pub fn input(
        what: impl Into<String>,
        problem: impl Into<String>,
        fix: impl Into<String>,
    ) -> Self {
        Error::Input {
            what: one_line(what.into()),
            problem: one_line(problem.into()),
            fix: one_line(fix.into()),
        }
    }

    /// A numerical failure with its cause and cure.
    pub fn numerical(
        what: impl Into<String>,
        problem: impl Into<String>,
        fix: impl Into<String>,
    ) -> Self {
        Error::Numerical {
            what: one_line(what.into()),
            problem: one_line(problem.into()),
            fix: one_line(fix.into()),
        }
    }

    /// An input file that cannot be read: always the user's to fix (path, permissions).
    pub fn unreadable(path: &Path, source: &std::io::Error) -> Self {
        if source.kind() == std::io::ErrorKind::InvalidData {
            // `read_to_string` on a binary file: readable, but not the text the reader needs.
            return Error::input(
                path.display().to_string(),
                "is not a text file (not valid UTF-8)",
                "give the TOML/JSON text file itself (not a binary, compressed or re-encoded copy)",
            );
        }
        Error::input(
            path.display().to_string(),
            format!("cannot read the file ({source})"),
            "check the path and that the file is readable",
        )
    }

    /// A failed write of an output file.
    pub fn io(path: &Path, action: &'static str, source: std::io::Error) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            action,
            source,
        }
    }

    /// Process exit status for this error: 2 for input the user can fix, 1 otherwise.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input { .. } | Error::Numerical { .. } => 2,
            Error::Io { .. } | Error::Internal(_) => 1,
        }
    }
}

/// Errors are printed on one line: fold any newline a caller (or a parser) put in.
fn one_line(s: String) -> String {
    if s.contains('\n') {
        s.split_whitespace().collect::<Vec<_>>().join(" ")
    } else {
        s
    }
}

/// Checks that a user-supplied number is finite and strictly positive.
pub fn require_positive(what: &str, value: f64, unit: &str) -> Result<f64> {
    if !value.is_finite() {
        return Err(Error::input(
            what,
            format!("{value} is not a finite number"),
            format!("give a positive number in {unit}"),
        ));
    }
    if value <= 0.0 {
        return Err(Error::input(
            what,
            format!("{value} {unit} is not positive"),
            format!("give a value > 0 {unit}"),
        ));
    }
    Ok(value)
}

/// The values a checked number may take (see [`require_in`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bounds {
    /// `> 0`
    Positive,
    /// `>= 0`
    NonNegative,
    /// `>= lo`
    AtLeast(f64),
    /// `[lo, hi]`
    Closed(f64, f64),
    /// `[lo, hi)`
    ClosedOpen(f64, f64),
    /// `(lo, hi]`
    OpenClosed(f64, f64),
}

impl Bounds {
    fn contains(self, v: f64) -> bool {
        match self {
            Bounds::Positive => v > 0.0,
            Bounds::NonNegative => v >= 0.0,
            Bounds::AtLeast(lo) => v >= lo,
            Bounds::Closed(lo, hi) => (lo..=hi).contains(&v),
            Bounds::ClosedOpen(lo, hi) => v >= lo && v < hi,
            Bounds::OpenClosed(lo, hi) => v > lo && v <= hi,
        }
    }

    fn describe(self) -> String {
        match self {
            Bounds::Positive => "> 0".into(),
            Bounds::NonNegative => ">= 0".into(),
            Bounds::AtLeast(lo) => format!(">= {lo}"),
            Bounds::Closed(lo, hi) => format!("in [{lo}, {hi}]"),
            Bounds::ClosedOpen(lo, hi) => format!("in [{lo}, {hi})"),
            Bounds::OpenClosed(lo, hi) => format!("in ({lo}, {hi}]"),
        }
    }
}

/// The one range check of user-supplied numbers: `value` must be finite and within `bounds`;
/// the error names `what`, the range with its `unit`, and `hint` (where the usual value comes
/// from, e.g. "SPEC §4: 0.35"; may be empty).
pub fn require_in(what: &str, value: f64, bounds: Bounds, unit: &str, hint: &str) -> Result<f64> {
    if value.is_finite() && bounds.contains(value) {
        return Ok(value);
    }
    let range = bounds.describe();
    let unit = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    let problem = if value.is_finite() {
        format!("{value}{unit} is not {range}")
    } else {
        format!("{value} is not a finite number")
    };
    let fix = if hint.is_empty() {
        format!("give a value {range}{unit}")
    } else {
        format!("give a value {range}{unit} ({hint})")
    };
    Err(Error::input(what, problem, fix))
}
