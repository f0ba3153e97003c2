//! `dpend`: the command line of the double-pendulum toolkit (the binary
//! `src/main.rs` calls [`main`]).
//!
//! A thin binary: parse (clap), check (`scenario`), run (one module per
//! command), report. Nothing is printed with `println!`: stdout goes
//! through `say!` (a write error returns an error), stderr through `note!`
//! (best effort).
//! Exit codes: 0 success (also when the reader of stdout goes away), 1 a
//! runtime error, 2 a usage error (bad flags, bad values, bad scenario file).

// The clap doc comments are help text, where `[default 1]` or `[model]`
// mean what they say, not intra-doc links.
#![allow(rustdoc::broken_intra_doc_links)]
// The binary's own library: public so that the fuzz targets (fuzz/) and the
// binary reach its parsers; not an API (no docs are built for it).
#![allow(missing_docs)]

pub mod args;
pub mod budget;
pub mod classify;
pub mod cli;
pub mod control;
pub mod error;
pub mod identify;
pub mod indicators;
pub mod linearize;
pub mod lyapunov;
pub mod map;
pub mod merge;
pub mod npy;
pub mod orbits;
pub mod output;
pub mod plot;
pub mod poincare;
pub mod replay;
pub mod run_file;
pub mod scenario;
pub mod serve;
pub mod signals;
pub mod simulate;

use crate::error::{note, say};
use clap::Parser;
use std::process::ExitCode;

fn presets() -> anyhow::Result<()> {
    say!("{:<26} DESCRIPTION", "NAME");
    for p in dpend::models::PRESETS {
        say!(
            "{:<26} {}",
            p.name,
            p.summary.split_whitespace().collect::<Vec<_>>().join(" ")
        );
    }
    say!();
    say!("Run one with: dpend simulate --preset NAME   (flags override its values)");
    Ok(())
}

/// `--flag -1e-3` as `--flag=-1e-3`: clap takes `-1e-3` for a short flag
/// (its negative-number test knows no exponents), so a negative number in
/// scientific notation after a long option is joined to it. Everything else
/// is passed on as it is.
fn join_negative_numbers(args: Vec<std::ffi::OsString>) -> Vec<std::ffi::OsString> {
    let mut out: Vec<std::ffi::OsString> = Vec::with_capacity(args.len());
    for a in args {
        let joined = match (out.last().and_then(|p| p.to_str()), a.to_str()) {
            (Some(prev), Some(v))
                if prev.starts_with("--")
                    && prev.len() > 2
                    && !prev.contains('=')
                    && v.starts_with('-')
                    && v.len() > 1
                    && v.parse::<f64>().is_ok() =>
            {
                Some(format!("{prev}={v}"))
            }
            _ => None,
        };
        match joined {
            Some(j) => {
                out.pop();
                out.push(j.into());
            }
            None => out.push(a),
        }
    }
    out
}

/// The whole program: what `dpend` does with its arguments, and its exit code.
pub fn main() -> ExitCode {
    signals::install();
    let argv = join_negative_numbers(std::env::args_os().collect());
    let cli = match cli::Cli::try_parse_from(argv) {
        Ok(cli) => cli,
        Err(e) => {
            // Help and version go to stdout (exit 0), usage errors to stderr
            // (exit 2). A closed stdout is not a failure; a full one is
            // (exit 1); a usage error keeps its 2 even when stderr is full.
            let code = e.exit_code();
            return match e.print() {
                Ok(()) => ExitCode::from(code as u8),
                Err(_) if e.use_stderr() => ExitCode::from(code as u8),
                Err(io) if io.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
                Err(io) => {
                    note!("error: cannot write to stdout: {io}");
                    ExitCode::FAILURE
                }
            };
        }
    };
    // A bad vector-instruction cap is refused before any work (the engine
    // would otherwise quietly ignore it).
    if let Err(e) = dpend_ensemble::simd::from_env() {
        note!("error: {e}");
        return ExitCode::from(2);
    }
    let result = match &cli.command {
        cli::Command::Presets => presets(),
        cli::Command::Simulate(args) => simulate::simulate(args),
        cli::Command::Poincare(args) => poincare::poincare(args),
        cli::Command::Lyapunov(args) => lyapunov::lyapunov(args),
        cli::Command::Indicators(args) => indicators::run(args),
        cli::Command::Orbits(args) => orbits::run(args),
        cli::Command::Classify(args) => classify::run(args),
        cli::Command::Linearize(args) => linearize::linearize(args),
        cli::Command::Linerr(args) => linearize::linerr(args),
        cli::Command::Plot(args) => plot::plot(args),
        cli::Command::Animate(args) => plot::animate(args),
        cli::Command::Map(cmd) => map::map_command(cmd),
        cli::Command::Merge(args) => merge::merge(args),
        cli::Command::Replay(args) => replay::replay(args),
        cli::Command::Control(cmd) => control::control(cmd),
        cli::Command::Serve(args) => serve::serve(args),
        cli::Command::Identify(args) => identify::identify(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if simulate::is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            note!("error: {e:#}");
            if e.downcast_ref::<error::UsageError>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}
