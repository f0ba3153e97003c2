//! What each fuzz target does with its input: one function per target, each
//! taking any bytes and panicking only when dpend is wrong (a panic in the
//! code under test, or a property below that does not hold).
//!
//! The targets in `fuzz/fuzz_targets/` call these, and so does the normal
//! test suite (`crates/dpend-cli/tests/fuzz_corpus.rs` includes this file
//! as a module), which feeds them every file of `fuzz/corpus/<target>/` and
//! `fuzz/regressions/<target>/`.
//!
//! A new target (for instance the log reader of a future command): a
//! function `pub fn NAME(data: &[u8])` here, `fuzz/fuzz_targets/NAME.rs`
//! calling it (copy one), a `[[bin]]` in `fuzz/Cargo.toml`, seeds in
//! `fuzz/corpus/NAME/`, and its name in [`TARGETS`]: `fuzz/run.sh` and the
//! corpus test take every target listed there.

use dpend::models::{Joint, Table};
use dpend_cli::args::{FrictionArgs, MethodArg, ModelArgs, SolverArgs, StateArgs};
use dpend_cli::{merge, npy as npy_format, scenario as sc};
use dpend_server::protocol::{self, ClientMsg, Incoming, Scenario};
use dpend_server::sim::Sim;

/// What a target does with one input.
pub type Target = fn(&[u8]);

/// Every target: (name, function).
pub const TARGETS: [(&str, Target); 6] = [
    ("scenario", scenario),
    ("drive_spec", drive_spec),
    ("torque_table", torque_table),
    ("npy", npy),
    ("side_file", side_file),
    ("protocol", protocol),
];

/// A drive spec that reads a file (`table:PATH`): the targets leave those
/// out (a path could name a FIFO or a terminal and block the run);
/// [`torque_table`] fuzzes the table's parser itself.
fn reads_a_file(spec: &str) -> bool {
    spec.split_once(':').map_or(spec, |(kind, _)| kind).trim() == "table"
}

/// A scenario file (TOML): parsed, then layered (no preset flag, no
/// command-line flags) and turned into everything a command asks of it: the
/// pendulum, the start, the end time, each integrator, the output spacing,
/// the friction and drives.
pub fn scenario(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(mut file) = sc::parse_scenario(text, "fuzz.toml") else {
        return;
    };
    // `[rig] params` names a file to read: the keys beside it are fuzzed
    // without it.
    if let Some(r) = &mut file.rig {
        r.params = None;
    }
    let drives = [&file.drive.shoulder, &file.drive.elbow, &file.drive.pivot];
    let file_reads = drives
        .iter()
        .any(|d| d.as_deref().is_some_and(reads_a_file));
    let (preset, config) = (None, None);
    let (model, state, solver) = (
        ModelArgs::default(),
        StateArgs::default(),
        SolverArgs::default(),
    );
    let src = sc::Sources {
        preset: &preset,
        config: &config,
        model: &model,
        state: &state,
        solver: &solver,
        params: &None,
        rig: &None,
    };
    let Ok(layered) = sc::layered_with(Some(file), &src) else {
        return;
    };
    let _ = layered.t_end(true, 10.0);
    let _ = layered.t_end(false, 10.0);
    let _ = layered.dt();
    for m in [MethodArg::Dopri5, MethodArg::Dop853, MethodArg::Rk4] {
        for allow_rk4 in [false, true] {
            let _ = layered.method(m, 1e-10, allow_rk4);
        }
    }
    let _ = layered.integrator(1e-11);
    if !file_reads {
        let _ = layered.forces(&FrictionArgs::default());
        let _ = layered.require_free("lyapunov");
    }
    let Ok(pendulum) = layered.pendulum() else {
        return;
    };
    let _ = layered.model_warnings(&pendulum, Some("map"));
    if let Ok(y0) = layered.initial_state(&pendulum) {
        assert!(
            y0.iter().all(|v| v.is_finite()),
            "initial_state accepted a non-finite state {y0:?}"
        );
        let _ = sc::start_warnings(&pendulum, &y0, layered.preset_name());
    }
}

/// A friction, torque or pivot spec as the flags take them (the first byte
/// picks the parser, the rest is the spec).
pub fn drive_spec(data: &[u8]) {
    let Some((&which, rest)) = data.split_first() else {
        return;
    };
    let Ok(spec) = std::str::from_utf8(rest) else {
        return;
    };
    let joint = if which & 1 == 0 {
        Joint::Shoulder
    } else {
        Joint::Elbow
    };
    match (which >> 1) % 4 {
        0 => {
            if let Ok(f) = sc::parse_friction(joint, spec) {
                // What the parser accepts, the model takes.
                let _ = format!("{f:?}");
            }
        }
        1 => {
            if !reads_a_file(spec) {
                if let Ok(d) = sc::parse_torque(joint, spec) {
                    assert!(d.validate().is_ok(), "{spec}: parsed, but {d:?} is invalid");
                    for t in [0.0, 0.5, 1.0, 1e9] {
                        let _ = d.torque(t);
                    }
                    let _ = d.breakpoints();
                }
            }
        }
        2 => {
            if let Ok(p) = sc::parse_pivot(spec) {
                for t in [0.0, 0.25, 1.0, 1e9] {
                    let _ = (p.position(t), p.velocity(t), p.acceleration(t));
                }
            }
        }
        _ => {
            let _ = sc::nums(spec, "fuzz", 1..=3);
        }
    }
}

/// A torque table (CSV, `--shoulder-torque table:FILE.csv`): parsed; an
/// accepted table is read back at its points, between them and outside.
pub fn torque_table(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(table) = Table::from_csv(text) else {
        return;
    };
    let times = table.times();
    assert!(!times.is_empty(), "an accepted table has no points");
    assert!(
        times.windows(2).all(|w| w[0] < w[1]),
        "an accepted table's times do not increase: {times:?}"
    );
    let (first, last) = (times[0], times[times.len() - 1]);
    for t in [first - 1.0, first, last, last + 1.0, f64::INFINITY] {
        let _ = table.value(t);
    }
    for w in times.windows(2).take(64) {
        let _ = table.value(w[0] + (w[1] - w[0]) / 2.0);
    }
}

/// An NPY file (`dpend merge`'s parts): parsed whole, and its header parsed
/// from a prefix as `merge` reads it. An accepted file is exactly its header
/// and the bytes its shape takes, and the header from [`npy_format::PREFIX_LEN`]
/// bytes is the header from the whole file.
pub fn npy(data: &[u8]) {
    let len = data.len() as u64;
    let whole = npy_format::parse(data);
    let prefix = &data[..data.len().min(npy_format::PREFIX_LEN)];
    let from_prefix = npy_format::parse_header(prefix, len);
    assert_eq!(
        whole.as_ref().map(|(h, _)| h),
        from_prefix.as_ref(),
        "the header from the first PREFIX_LEN bytes differs from the whole file's"
    );
    // A file larger than the bytes at hand (merge reads a prefix of a file
    // whose length it knows): never a panic, and never more than the file.
    for claimed in [len + 1, len + (1 << 40), u64::MAX] {
        if let Ok(h) = npy_format::parse_header(prefix, claimed) {
            assert_eq!(h.data_offset as u64 + h.data_len, claimed);
        }
    }
    if let Ok((h, body)) = whole {
        assert_eq!(h.data_offset as u64 + h.data_len, len);
        assert_eq!(body.len() as u64, h.data_len);
        assert_eq!(npy_format::values(body).len() as u64, h.data_len / 8);
        assert_eq!(npy_format::data_len(&h.shape), Some(h.data_len));
    }
}

/// A map's side file (`FILE.json`, as `dpend merge` reads a part's): parsed
/// and checked; an accepted one agrees with the NPY header of its own shape.
pub fn side_file(data: &[u8]) {
    let Ok(side) = merge::parse_side(data) else {
        return;
    };
    let Ok(head) = npy_format::header(&side.shape) else {
        return;
    };
    let Some(data_len) = npy_format::data_len(&side.shape) else {
        return;
    };
    let header = npy_format::parse_header(&head, head.len() as u64 + data_len);
    let Ok(header) = header else {
        panic!(
            "the NPY header written for shape {:?} does not parse: {header:?}",
            side.shape
        );
    };
    assert_eq!(
        merge::check_part(&side, &header),
        Ok(()),
        "a side file disagrees with the header of its own shape"
    );
}

/// What the live view's server does with the messages of one connection:
/// each line of the input is one text message, decoded as the server does
/// and acted on (start, set, reset, and a frame or two of the run).
pub fn protocol(data: &[u8]) {
    /// The server's default limit, bytes.
    const MAX_BYTES: usize = 16 * 1024;
    let mut sim: Option<Sim> = None;
    let mut start: Option<Scenario> = None;
    for line in data.split(|&b| b == b'\n').take(16) {
        assert!(
            protocol::decode(Incoming::Binary(line), MAX_BYTES).is_err(),
            "a binary message was accepted"
        );
        let Ok(msg) = protocol::decode(Incoming::Text(line), MAX_BYTES) else {
            continue;
        };
        match msg {
            ClientMsg::Start(s) => {
                assert!(s.validate().is_ok(), "decode accepted an invalid start");
                start = Some(s);
                sim = Sim::new(s).ok();
            }
            ClientMsg::Reset {} => {
                if let Some(s) = start {
                    sim = Sim::new(s).ok();
                }
            }
            ClientMsg::Set(p) => {
                if let Some(sim) = sim.as_mut() {
                    let _ = sim.set(&p);
                }
            }
            ClientMsg::Control(p) => {
                if let Some(sim) = sim.as_mut() {
                    let _ = sim.set_control(sim.control().apply(&p));
                }
            }
            ClientMsg::Pause {} | ClientMsg::Resume {} => {}
        }
        // A frame of a small run (a run of hundreds of pendulums is only
        // slow, and the fuzzer's time is better spent on other inputs).
        if let Some(s) = sim.as_mut() {
            if s.scenario().n <= 4 {
                if let Ok(f) = s.advance() {
                    assert!(f.t.is_finite(), "frame time {}", f.t);
                }
            }
        }
    }
}
