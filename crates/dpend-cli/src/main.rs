//! `dpend`: the command line of the double-pendulum toolkit.
//!
//! A thin binary: parse (clap), check (`config`), run (`simulate`), report.
//! Exit codes: 0 success (also when the reader of stdout goes away), 1 a
//! runtime error, 2 a usage error (bad flags, bad values, bad scenario file).

// The clap doc comments are help text, where `[default 1]` or `[model]`
// mean what they say, not intra-doc links.
#![allow(rustdoc::broken_intra_doc_links)]

mod args;
mod classify;
mod cli;
mod error;
mod linearize;
mod lyapunov;
mod map;
mod merge;
mod npy;
mod output;
mod plot;
mod poincare;
mod scenario;
mod serve;
mod simulate;

use clap::Parser;
use std::process::ExitCode;

fn presets() {
    println!("{:<26} DESCRIPTION", "NAME");
    for p in dpend::models::PRESETS {
        println!(
            "{:<26} {}",
            p.name,
            p.summary.split_whitespace().collect::<Vec<_>>().join(" ")
        );
    }
    println!();
    println!("Run one with: dpend simulate --preset NAME   (flags override its values)");
}

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    let result = match &cli.command {
        cli::Command::Presets => {
            presets();
            Ok(())
        }
        cli::Command::Simulate(args) => simulate::simulate(args),
        cli::Command::Poincare(args) => poincare::poincare(args),
        cli::Command::Lyapunov(args) => lyapunov::lyapunov(args),
        cli::Command::Classify(args) => classify::run(args),
        cli::Command::Linearize(args) => linearize::linearize(args),
        cli::Command::Linerr(args) => linearize::linerr(args),
        cli::Command::Plot(args) => plot::plot(args),
        cli::Command::Animate(args) => plot::animate(args),
        cli::Command::Map(args) => map::map(args),
        cli::Command::Merge(args) => merge::merge(args),
        cli::Command::Serve(args) => serve::serve(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if simulate::is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            if e.downcast_ref::<error::UsageError>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}
