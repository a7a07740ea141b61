//! The `aggfab` command line: parses, calls the library, prints. No physics here.

mod cli;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "aggfab",
    version,
    about = "Design, slice, fire and test 3D-printed ceramic aggregates",
    long_about = "aggfab carries an engineered aggregate (tetrapod, dolos, tetrahedron, star...) from shape to \
verdict: geometry and STL, FDM slicing for ceramic feedstock, debinding and sintering, shrinkage \
pre-compensation, a DEM packing, and each particle's local stress and Weibull failure under the design load.\n\n\
Exit status: 0 success, 2 bad usage or bad input (the message names the field and the fix), 1 internal failure."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Carry a design from shape to verdict: run the stages a scene's goals need (cached).
    Run(cli::run::RunArgs),
    /// Build an aggregate as a union of capsules, measure it and export a watertight STL.
    Shape(cli::shape::ShapeArgs),
    /// Slice an STL into G-code for a consumer FDM printer (contours + rectilinear infill).
    Slice(cli::slice::SliceArgs),
    /// Simulate debinding (mass loss, defect risk) and sintering shrinkage in a furnace program.
    Thermal(cli::thermal::ThermalArgs),
    /// Pre-scale an STL so that the sintered part comes out at nominal size.
    Compensate(cli::compensate::CompensateArgs),
    /// Pour or compress a packing of aggregates with the DEM (SPEC §4).
    Pack(Box<cli::pack::PackArgs>),
    /// Pack the sintered aggregates and judge the expected share that breaks (local stress, Weibull).
    Validate(Box<cli::validate::ValidateArgs>),
    /// One particle under given contact loads: peak tensile stress, where, failure probability.
    Strength(Box<cli::strength::StrengthArgs>),
    /// Porosity, tortuosity and lattice-Boltzmann permeability of a packing section (SPEC §4b).
    Flow(Box<cli::flow::FlowArgs>),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // A panic is a bug, not a user error: report it as an internal failure (exit 1).
    let outcome = std::panic::catch_unwind(|| match cli.command {
        Command::Run(args) => cli::run::run(args),
        Command::Shape(args) => cli::shape::run(args),
        Command::Slice(args) => cli::slice::run(args),
        Command::Thermal(args) => cli::thermal::run(args),
        Command::Compensate(args) => cli::compensate::run(args),
        Command::Pack(args) => cli::pack::run(*args),
        Command::Validate(args) => cli::validate::run(*args),
        Command::Strength(args) => cli::strength::run(*args),
        Command::Flow(args) => cli::flow::run(*args),
    });
    match outcome {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(e)) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
        Err(_) => {
            eprintln!(
                "error: internal failure (a panic; please report the command that caused it)"
            );
            ExitCode::from(1)
        }
    }
}
