//! `dpend`: the command line of the double-pendulum toolkit (all of it is in
//! the crate's library, `src/lib.rs`).

fn main() -> std::process::ExitCode {
    dpend_cli::main()
}
