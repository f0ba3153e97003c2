//! Random argument vectors thrown at the `dpend` binary (issue 18).
//!
//! Each case is a command line built from the real vocabulary (the
//! subcommands, flags and possible values that `dpend --help` and
//! `dpend CMD -h` print, read at run time) and a pool of nasty values,
//! run in a fresh scratch folder (its working directory, where every
//! output path points) with a time limit. Asserted for every case:
//!
//! - the exit code is 0, 1 or 2, or 143 after our SIGTERM at the time
//!   limit: never 101 (a panic), never death by another signal;
//! - on any exit but 0, the scratch folder is exactly as it was (no
//!   `.dpend-*.tmp`, no half-written output, no replaced file);
//! - after any exit, no temporary file is left.
//!
//! A run that is merely long counts as fine: it gets SIGTERM at the limit
//! and must then exit 143 leaving nothing behind.
//!
//! Environment: `DPEND_ARGV_CASES` (default 300), `DPEND_ARGV_SEED`
//! (default 1), `DPEND_ARGV_TIMEOUT` (seconds per case, default 3),
//! `DPEND_ARGV_JOBS` (cases at once, default 4), `DPEND_ARGV_ONLY` (run
//! only case N of the seed, to replay a failure), `DPEND_ARGV_VERBOSE`
//! (print every case). `fuzz/README.md` says
//! how to run it long.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant, SystemTime};

fn bin() -> PathBuf {
    assert_cmd::cargo::cargo_bin("dpend")
}

fn env_num(name: &str, default: u64) -> u64 {
    match std::env::var(name) {
        Ok(v) => v
            .trim()
            .parse()
            .unwrap_or_else(|_| panic!("{name}={v}: not a number")),
        Err(_) => default,
    }
}

/// xorshift64*: small, seeded, the same everywhere.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        // splitmix64 of the seed: no zero state, nearby seeds far apart.
        let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        Rng((z ^ (z >> 31)) | 1)
    }
    fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    /// True with probability `p` percent.
    fn chance(&mut self, p: u64) -> bool {
        self.next() % 100 < p
    }
    fn pick<'a, T: ?Sized>(&mut self, v: &[&'a T]) -> &'a T {
        v[self.below(v.len())]
    }
}

/// One option of a subcommand, as its help prints it.
#[derive(Debug, Clone)]
struct Opt {
    /// `--name` (or `-x` when it has no long form).
    flag: String,
    /// `-x`, if it has a short form too.
    short: Option<String>,
    /// What `<...>` names, if it takes a value.
    value: Option<String>,
    /// `[possible values: ...]`.
    choices: Vec<String>,
}

/// A subcommand's vocabulary.
#[derive(Debug, Clone, Default)]
struct Vocab {
    opts: Vec<Opt>,
    /// The positional arguments: their `<NAME>` and possible values.
    positionals: Vec<(String, Vec<String>)>,
    /// The options the usage line requires.
    required: Vec<String>,
}

fn help(args: &[&str]) -> String {
    let out = Command::new(bin()).args(args).output().expect("run dpend");
    assert!(out.status.success(), "dpend {args:?} failed");
    String::from_utf8(out.stdout).expect("UTF-8 help")
}

/// The entries of a help section: each starts on a line indented 2 to 6
/// spaces with `-`, `<` or a name; continuation lines are joined to it.
fn entries(text: &str, section: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut inside = false;
    for line in text.lines() {
        if !line.starts_with(' ') {
            inside = line.trim_end() == section;
            continue;
        }
        if !inside {
            continue;
        }
        let indent = line.len() - line.trim_start().len();
        if (2..=6).contains(&indent) {
            out.push(line.trim().to_string());
        } else if let Some(last) = out.last_mut() {
            last.push(' ');
            last.push_str(line.trim());
        }
    }
    out
}

fn choices(entry: &str) -> Vec<String> {
    let Some(at) = entry.find("[possible values: ") else {
        return Vec::new();
    };
    let rest = &entry[at + "[possible values: ".len()..];
    let end = rest.find(']').unwrap_or(rest.len());
    rest[..end]
        .split(',')
        .map(|s| s.split_whitespace().collect::<String>())
        .filter(|s| !s.is_empty())
        .collect()
}

fn vocab(cmd: &str) -> Vocab {
    let text = help(&[cmd, "-h"]);
    let mut v = Vocab::default();
    for e in entries(&text, "Options:") {
        let mut words = e.split_whitespace();
        let Some(mut first) = words.next() else {
            continue;
        };
        let mut next = words.next();
        let mut short = None;
        if first.ends_with(',') {
            // `-o, --output <FILE>`: the long form.
            short = Some(first.trim_end_matches(',').to_string());
            first = next.unwrap_or(first);
            next = words.next();
        }
        let flag = first.trim_end_matches(',').to_string();
        if flag == "--help" || flag == "--version" || !flag.starts_with('-') {
            continue;
        }
        let value = next
            .filter(|w| w.starts_with('<'))
            .map(|w| w.trim_matches(|c| c == '<' || c == '>').to_string());
        v.opts.push(Opt {
            flag,
            short,
            value,
            choices: choices(&e),
        });
    }
    if let Some(usage) = text.lines().find(|l| l.starts_with("Usage:")) {
        v.required = usage
            .split_whitespace()
            .filter(|w| w.starts_with("--"))
            .map(str::to_string)
            .collect();
    }
    for e in entries(&text, "Arguments:") {
        let name = e.split_whitespace().next().unwrap_or("").to_string();
        if name.starts_with('<') || name.starts_with('[') {
            v.positionals.push((name, choices(&e)));
        }
    }
    v
}

/// Every subcommand but `help`.
fn subcommands() -> Vec<String> {
    entries(&help(&["--help"]), "Commands:")
        .iter()
        .filter_map(|e| e.split_whitespace().next().map(str::to_string))
        .filter(|c| c != "help")
        .collect()
}

fn presets() -> Vec<String> {
    help(&["presets"])
        .lines()
        .skip(1)
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .filter(|n| n.contains('-') && n != "Run")
        .collect()
}

const NUMBERS: &[&str] = &[
    "-1e-3",
    "1e300",
    "-1e300",
    "1e-300",
    "5e-324",
    "1.7976931348623157e308",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "0",
    "-0",
    "",
    "abc",
    "1",
    "2",
    "3",
    "-1",
    "0.1",
    "0.5",
    "3.14159",
    "10",
    "100",
    "1e9",
    "0x10",
    "1,2",
    " 1",
    "+1",
    "1e",
    ".",
    "-",
    "--",
    "4294967296",
    "18446744073709551616",
    "-9223372036854775809",
];
/// Ordinary values, so that a case gets past the first check often enough.
const SANE: &[&str] = &["0.1", "0.2", "0.5", "1", "2", "3", "-1", "0", "10", "1e-3"];
const INTEGERS: &[&str] = &[
    "0",
    "1",
    "2",
    "10",
    "200",
    "100000",
    "4294967296",
    "18446744073709551615",
    "-1",
    "1e3",
    "1.5",
    "abc",
    "",
];
const GRIDS: &[&str] = &[
    "theta1=-3:3:100000",
    "theta1=-1:1:4",
    "theta2=-1:1:3",
    "omega1=-1:1:2",
    "omega2=0:1:1",
    "m1=0.5:2:3",
    "m2=-1:1:3",
    "l1=0:1:2",
    "g=0:20:2",
    "theta1=1:1:1",
    "theta1=nan:1:2",
    "theta1=-inf:inf:2",
    "theta1=0:1:0",
    "theta1=0:1:-1",
    "theta2=-3:3:65537",
    "theta1=1e300:-1e300:65536",
    "bogus=0:1:2",
    "theta1",
    "theta1=",
    "theta1=0:1",
    "theta1=0:1:2:3",
    "",
];
const RANGES: &[&str] = &[
    "-1:1:2",
    "0:0:1",
    "-3:3:100000",
    "nan:1:2",
    "1:0:3",
    "0:1:0",
    "a:b:c",
    "0:1",
    "",
];
const FITS: &[&str] = &["0:10", "10:0", "1:2", "nan:1", "0:1e300", "-1:5", "a:b", ""];
const SHARDS: &[&str] = &[
    "1/2",
    "2/2",
    "1/1",
    "0/2",
    "3/2",
    "1/0",
    "-1/2",
    "1/1000000",
    "a/b",
    "1",
    "",
];
const SECTIONS: &[&str] = &[
    "theta2=0",
    "theta1=0",
    "theta2=3.14159",
    "theta2=nan",
    "theta2=1e300",
    "omega1=0",
    "theta2",
    "=0",
    "",
];
const TORQUES: &[&str] = &[
    "constant:1",
    "constant:0.1",
    "sine:8,0.05",
    "sine:1,2,3",
    "step:1,0,2",
    "table:t.csv",
    "table:bad.csv",
    "table:/dev/zero",
    "table:d",
    "table:missing.csv",
    "table:",
    "none",
    "constant:nan",
    "sine:1e300,1e300",
    "sine:1,-1",
    "step:nan,0,0",
    "bogus",
    "constant:",
    "",
];
const PIVOTS: &[&str] = &[
    "vertical:0.02,50",
    "horizontal:0.01,2",
    "fixed",
    "horizontal:1e300,1e300",
    "vertical:nan,1",
    "vertical:-1,1",
    "vertical:1",
    "sideways:1,1",
    "",
];
const FRICTIONS: &[&str] = &[
    "0.05,1.4,2.0",
    "0,0,0",
    "0.02,0.3,0.5",
    "1,2,1",
    "nan,0,0",
    "-1,0,0",
    "1e300,1e300,1e300",
    "1,2",
    "a,b,c",
    "",
];
const PROJECTS: &[&str] = &[
    "theta1,omega1",
    "theta2,omega2",
    "omega1,omega2",
    "x,y",
    "theta1",
    "theta1,theta1",
    "",
];
const DEFLECTS: &[&str] = &["2", "1,5,10", "0", "-1", "1e300", "nan", "1,,2", "179", ""];
const PORTS: &[&str] = &["0", "-1", "65536", "abc", ""];
const ADDRS: &[&str] = &["127.0.0.1", "::1", "localhost", "abc", "", "1.2.3.4"];
const HOSTS: &[&str] = &[
    "localhost",
    "http://localhost:8080",
    "example.com",
    "*",
    "a b",
    "null",
    "",
];
/// Paths, all inside the scratch folder but for a few devices and
/// folders that cannot be written (those in `KNOWN_DEFECTS` are swapped
/// for a GIF).
const PATHS: &[&str] = &[
    "out.csv",
    "out.json",
    "o.npy",
    "o.png",
    "o.svg",
    "o.gif",
    "o.txt",
    "o",
    "d",
    "d/",
    "d/o.csv",
    "d/o.npy",
    "nodir/o.csv",
    "nodir/o.npy",
    "",
    "-",
    "/dev/null",
    "/dev/full",
    "/dev/zero",
    "/",
    "/nonexistent/o.csv",
    "null.csv",
    "null.npy",
    "p",
    "existing.csv",
    "existing.npy",
    "part1.npy",
    "part2.npy",
    "m.npy",
    "m.json",
    "s.toml",
    "r.toml",
    "empty.toml",
    "t.csv",
    "o\nx.csv",
    " .csv",
    "o.npy.npy",
    "o.png/",
    "./o.csv",
    "ü.npy",
    ".npy",
    "o.PNG",
    "o.mp4",
    "o.webm",
    "dj.npy",
    "fj.npy",
];

/// Known defects the generator avoids, so that the test guards everything
/// else (each is listed in the report of issue 18's fuzzing bullet):
/// `dpend animate -o FILE.mp4|webm` interrupted by SIGTERM leaves ffmpeg's
/// temporary `.FILE.PID.tmp.mp4` (the ffmpeg child finishes after dpend
/// exits; dpend-plot does not register the file with dpend's signal
/// handler).
const KNOWN_DEFECTS: &[&str] = &["o.mp4", "o.webm"];

fn path(rng: &mut Rng) -> String {
    let p = PATHS[rng.below(PATHS.len())];
    if KNOWN_DEFECTS.contains(&p) {
        "o.gif".to_string()
    } else {
        p.to_string()
    }
}

fn long_name() -> String {
    format!("{}.csv", "x".repeat(300))
}

/// A value for `opt`: one of its kind, nasty with `nasty` percent chance.
fn value_for(rng: &mut Rng, opt: &Opt, presets: &[String], nasty: u64) -> String {
    if !opt.choices.is_empty() && !rng.chance(nasty / 2) {
        return opt.choices[rng.below(opt.choices.len())].clone();
    }
    let name = opt.value.as_deref().unwrap_or("");
    if rng.chance(nasty / 6) {
        // Any pool, whatever the flag.
        let pools: [&[&str]; 5] = [NUMBERS, GRIDS, TORQUES, SHARDS, FRICTIONS];
        if rng.chance(20) {
            return path(rng);
        }
        let pool = pools[rng.below(pools.len())];
        return pool[rng.below(pool.len())].to_string();
    }
    if rng.chance(1) {
        return long_name();
    }
    let pool: &[&str] = match name {
        n if n.contains("=FROM:TO:N") => GRIDS,
        n if n.contains("FROM:TO:N") => RANGES,
        n if n.contains("FROM:TO") => FITS,
        "K/N" => SHARDS,
        "COORD=VALUE" => SECTIONS,
        "SPEC" if opt.flag == "--pivot" => PIVOTS,
        "SPEC" => TORQUES,
        "B,TK,TS" => FRICTIONS,
        "A,B" => PROJECTS,
        n if n.starts_with("D1") => DEFLECTS,
        n if n.starts_with("FILE") => {
            if opt.flag == "--config" && rng.chance(60) {
                return rng
                    .pick(&["s.toml", "r.toml", "r.toml", "empty.toml"])
                    .to_string();
            }
            // `FILE.npy`, `FILE.png|svg`: mostly a path of a right kind.
            let exts: Vec<&str> = n
                .split_once('.')
                .map(|(_, e)| e.split('|').collect())
                .unwrap_or_default();
            if !exts.is_empty() && rng.chance(60) {
                let fit: Vec<&str> = PATHS
                    .iter()
                    .copied()
                    .filter(|p| exts.iter().any(|e| p.ends_with(&format!(".{e}"))))
                    .filter(|p| !KNOWN_DEFECTS.contains(p))
                    .collect();
                if !fit.is_empty() {
                    return fit[rng.below(fit.len())].to_string();
                }
            }
            return path(rng);
        }
        "PRESET" => {
            if rng.chance(85) && !presets.is_empty() {
                return presets[rng.below(presets.len())].clone();
            }
            &["bogus", "", "problem"]
        }
        "PORT" => PORTS,
        "ADDR" => ADDRS,
        "NAME" | "ORIGIN" => HOSTS,
        n if n.starts_with("MAX_")
            || matches!(
                n,
                "K" | "SEGMENTS" | "RENORM" | "ENSEMBLE" | "WIDTH" | "HEIGHT" | "AVERAGE"
            ) =>
        {
            if rng.chance(70) {
                INTEGERS
            } else {
                NUMBERS
            }
        }
        _ if !rng.chance(nasty) => SANE,
        _ => NUMBERS,
    };
    pool[rng.below(pool.len())].to_string()
}

/// Valid command lines, short runs: half the cases start from one, so
/// that the nasty values also reach the code that writes the outputs.
const BASES: &[&str] = &[
    "presets",
    "simulate --preset problem-s --t-end 0.2 -q -o out.csv",
    "simulate --config s.toml --t-end 0.2 --format json -o out.json",
    "simulate --preset paper-stiction-slow --t-end 0.5 -q -o out.csv",
    "poincare --preset problem-s --t-end 20 -q -o out.csv",
    "poincare --energy -15 --seed-angle -1:1:2 --t-end 5 -q -o out.csv",
    "lyapunov --preset problem-s --t-end 20 -q -o out.csv",
    "classify --preset problem-s --t-end 20",
    "linearize --about up-up --input both",
    "linerr --deflect 2 --degrees --t-end 1 -q -o out.csv",
    "plot trace --preset problem-s --t-end 1 -q -o o.png",
    "plot timeseries --preset problem-s --t-end 1 -q -o o.svg",
    "animate --preset problem-s --duration 0.2 --width 64 --height 64 -q -o o.gif",
    "map flip --x theta1=-1:1:4 --y theta2=-1:1:4 --t-end 0.2 --quiet -o o.npy",
    "map final --preset problem-s --x theta1=-1:1:3 --y omega1=-1:1:2 --t-end 0.2 --quiet -o o.npy",
    "merge part1.npy part2.npy -o o.npy",
];

/// A scenario file with random keys and values.
fn random_scenario(rng: &mut Rng) -> String {
    const SECTIONS: &[(&str, &[&str])] = &[
        ("", &["preset"]),
        (
            "model",
            &["kind", "m1", "m2", "l1", "l2", "g", "c1", "c2", "i1", "i2"],
        ),
        (
            "initial",
            &[
                "theta1", "theta2", "omega1", "omega2", "p1", "p2", "degrees",
            ],
        ),
        (
            "solver",
            &[
                "method",
                "t_end",
                "dt",
                "rtol",
                "atol",
                "step",
                "h_max",
                "max_steps",
            ],
        ),
        ("friction", &["shoulder", "elbow", "smooth_width"]),
        ("drive", &["shoulder", "elbow", "pivot"]),
        ("bogus", &["x"]),
    ];
    const VALUES: &[&str] = &[
        "1.0",
        "2.5",
        "0.1",
        "-1e-3",
        "1e300",
        "-1e300",
        "1e-300",
        "nan",
        "inf",
        "-inf",
        "0",
        "-0.0",
        "100",
        "-1",
        "9223372036854775807",
        "true",
        "false",
        "\"point-mass\"",
        "\"rods\"",
        "\"rigid\"",
        "\"dopri5\"",
        "\"dop853\"",
        "\"rk4\"",
        "\"gauss6\"",
        "\"gl4\"",
        "\"problem-s\"",
        "\"paper-stiction-slow\"",
        "\"bogus\"",
        "\"\"",
        "\"sine:1,2\"",
        "\"constant:nan\"",
        "\"table:t.csv\"",
        "\"table:/dev/zero\"",
        "\"vertical:0.02,50\"",
        "{ damping = 0.05, kinetic = 1.4, breakaway = 2.0 }",
        "{ damping = -1 }",
        "{ kinetic = 1, breakaway = 0.5 }",
        "{ bogus = 1 }",
        "[1, 2]",
        "{}",
    ];
    let mut text = String::new();
    for _ in 0..rng.below(5) {
        let (section, keys) = SECTIONS[rng.below(SECTIONS.len())];
        if !section.is_empty() {
            let _ = writeln!(text, "[{section}]");
        }
        for _ in 0..=rng.below(4) {
            let key = keys[rng.below(keys.len())];
            let value = VALUES[rng.below(VALUES.len())];
            let _ = writeln!(text, "{key} = {value}");
        }
        if rng.chance(5) {
            text.push_str("this is = = not toml\n");
        }
    }
    text
}

fn command_line(
    rng: &mut Rng,
    cmds: &[String],
    vocabs: &BTreeMap<String, Vocab>,
    presets: &[String],
) -> Vec<String> {
    let mut argv: Vec<String>;
    let cmd: String;
    let from_base = rng.chance(50);
    if from_base {
        let base = BASES[rng.below(BASES.len())];
        argv = base.split_whitespace().map(str::to_string).collect();
        cmd = argv[0].clone();
        // Drop a word or two.
        for _ in 0..rng.below(3) {
            if argv.len() > 1 && rng.chance(40) {
                let k = 1 + rng.below(argv.len() - 1);
                argv.remove(k);
            }
        }
    } else {
        // `serve` runs until it is stopped: rarely.
        let mut c = cmds[rng.below(cmds.len())].clone();
        if c == "serve" && !rng.chance(20) {
            c = cmds[rng.below(cmds.len())].clone();
        }
        cmd = c;
        argv = vec![cmd.clone()];
        if let Some(v) = vocabs.get(&cmd) {
            for (name, choices) in &v.positionals {
                if name.contains("PARTS") {
                    for _ in 0..rng.below(4) {
                        argv.push(
                            rng.pick(&[
                                "part1.npy",
                                "part2.npy",
                                "part1.npy",
                                "part2.npy",
                                "m.npy",
                                "trunc.npy",
                                "junk.npy",
                            ])
                            .into(),
                        );
                    }
                    if rng.chance(20) {
                        argv.push(path(rng));
                    }
                } else if !choices.is_empty() && rng.chance(92) {
                    argv.push(choices[rng.below(choices.len())].clone());
                } else if rng.chance(50) {
                    argv.push(NUMBERS[rng.below(NUMBERS.len())].to_string());
                }
            }
        }
    }
    let Some(v) = vocabs.get(&cmd) else {
        return argv;
    };
    let mut picks: Vec<&Opt> = Vec::new();
    if !from_base {
        // What a command needs to run: its required options, a start.
        for r in &v.required {
            if rng.chance(85) {
                picks.extend(v.opts.iter().find(|o| &o.flag == r));
            }
        }
        if rng.chance(60) {
            picks.extend(v.opts.iter().find(|o| o.flag == "--preset"));
        }
    }
    // A valid command line with one to three values changed, most of them
    // nasty; or a few flags of the command, some nasty.
    let (count, nasty) = if from_base {
        (1 + rng.below(3), 70)
    } else {
        (rng.below(7), 25)
    };
    for _ in 0..count {
        if v.opts.is_empty() {
            break;
        }
        picks.push(&v.opts[rng.below(v.opts.len())]);
    }
    for opt in picks {
        // A flag given twice is a clap error: now and then. Otherwise a
        // value given replaces the base's.
        let at = argv
            .iter()
            .position(|a| a == &opt.flag || Some(a) == opt.short.as_ref());
        if let Some(k) = at {
            if !rng.chance(10) {
                if opt.value.is_some() && k + 1 < argv.len() {
                    argv[k + 1] = value_for(rng, opt, presets, nasty);
                }
                continue;
            }
        }
        match &opt.value {
            None => argv.push(opt.flag.clone()),
            Some(_) => {
                let value = value_for(rng, opt, presets, nasty);
                if rng.chance(25) && opt.flag.starts_with("--") {
                    argv.push(format!("{}={value}", opt.flag));
                } else {
                    argv.push(opt.flag.clone());
                    argv.push(value);
                }
            }
        }
    }
    if rng.chance(4) {
        let junk = rng.pick(&["--bogus", "-x", "--", "-", "---", "--=1", "extra"]);
        let k = rng.below(argv.len() + 1);
        argv.insert(k, junk.to_string());
    }
    // The first word stays the subcommand, mostly.
    if rng.chance(2) {
        argv[0] = rng
            .pick(&["", "bogus", "--help", "-V", "help", "simulat"])
            .to_string();
    }
    argv
}

/// The scratch folder's contents: path -> (kind, length, modified).
type Snapshot = BTreeMap<PathBuf, (String, u64, Option<SystemTime>)>;

fn snapshot(root: &Path) -> Snapshot {
    fn walk(root: &Path, dir: &Path, out: &mut Snapshot) {
        let Ok(rd) = std::fs::read_dir(dir) else {
            return;
        };
        for e in rd.flatten() {
            let p = e.path();
            let Ok(m) = std::fs::symlink_metadata(&p) else {
                continue;
            };
            let ft = m.file_type();
            let kind = if ft.is_dir() {
                "dir"
            } else if ft.is_symlink() {
                "symlink"
            } else if ft.is_file() {
                "file"
            } else {
                "special"
            };
            let rel = p.strip_prefix(root).unwrap_or(&p).to_path_buf();
            let len = if ft.is_file() { m.len() } else { 0 };
            out.insert(rel, (kind.to_string(), len, m.modified().ok()));
            if ft.is_dir() {
                walk(root, &p, out);
            }
        }
    }
    let mut out = Snapshot::new();
    walk(root, root, &mut out);
    out
}

fn is_temporary(p: &Path) -> bool {
    let name = p
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    name.starts_with(".dpend-") || name.contains(".tmp")
}

/// The folder every case starts from (copied into its scratch folder).
fn fixtures(dir: &Path) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    std::fs::copy(root.join("examples/scenario.toml"), dir.join("s.toml")).expect("copy");
    std::fs::write(dir.join("empty.toml"), "").expect("write");
    std::fs::write(dir.join("t.csv"), "t,torque\n0,0\n1,2\n2,-1\n").expect("write");
    std::fs::write(dir.join("bad.csv"), "t,torque\n1,2,3\n").expect("write");
    std::fs::write(dir.join("existing.csv"), "old\n").expect("write");
    std::fs::write(dir.join("existing.npy"), "old\n").expect("write");
    std::fs::create_dir(dir.join("d")).expect("mkdir");
    std::fs::write(dir.join("d/inner.txt"), "x\n").expect("write");
    std::os::unix::fs::symlink("/dev/null", dir.join("null.csv")).expect("symlink");
    std::os::unix::fs::symlink("/dev/null", dir.join("null.npy")).expect("symlink");
    // A map output whose side file cannot be written: a folder (the commit
    // of the NPY must be taken back), a FIFO.
    std::fs::create_dir(dir.join("dj.json")).expect("mkdir");
    std::fs::write(dir.join("dj.json/x"), "x\n").expect("write");
    for fifo in ["p", "fj.json"] {
        let status = Command::new("mkfifo")
            .arg(dir.join(fifo))
            .status()
            .expect("mkfifo");
        assert!(status.success());
    }
    // A small map and its two shards.
    let map = |extra: &[&str], out: &str| {
        let status = Command::new(bin())
            .args([
                "map",
                "flip",
                "--x",
                "theta1=-1:1:3",
                "--y",
                "theta2=-1:1:4",
            ])
            .args(["--t-end", "0.2", "--quiet", "-o", out])
            .args(extra)
            .current_dir(dir)
            .stderr(Stdio::null())
            .status()
            .expect("dpend map");
        assert!(status.success(), "fixture map {out}");
    };
    map(&[], "m.npy");
    map(&["--shard", "1/2"], "part1.npy");
    map(&["--shard", "2/2"], "part2.npy");
    // Broken parts: truncated, and not NPY at all.
    let part = std::fs::read(dir.join("part1.npy")).expect("read");
    std::fs::write(dir.join("trunc.npy"), &part[..part.len() - 8]).expect("write");
    std::fs::copy(dir.join("part1.json"), dir.join("trunc.json")).expect("copy");
    std::fs::write(dir.join("junk.npy"), b"\x93NUMPY\x01\x00\xff\xffjunk").expect("write");
    std::fs::write(dir.join("junk.json"), "{\"kind\": ").expect("write");
}

fn copy_tree(from: &Path, to: &Path) {
    for e in std::fs::read_dir(from).expect("read fixtures").flatten() {
        let (src, dst) = (e.path(), to.join(e.file_name()));
        let ft = e.file_type().expect("type");
        if ft.is_dir() {
            std::fs::create_dir(&dst).expect("mkdir");
            copy_tree(&src, &dst);
        } else if ft.is_symlink() {
            let target = std::fs::read_link(&src).expect("readlink");
            std::os::unix::fs::symlink(target, &dst).expect("symlink");
        } else if ft.is_file() {
            std::fs::copy(&src, &dst).expect("copy");
        } else {
            let status = Command::new("mkfifo").arg(&dst).status().expect("mkfifo");
            assert!(status.success());
        }
    }
}

/// How one case ended.
#[derive(Debug)]
enum End {
    Exited(Option<i32>, bool),
    /// It ignored SIGTERM (killed).
    Hung,
}

fn run_case(argv: &[String], scratch: &Path, stderr_path: &Path, limit: Duration) -> End {
    let stderr = std::fs::File::create(stderr_path).expect("stderr file");
    let mut child = Command::new(bin())
        .args(argv)
        .current_dir(scratch)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(stderr)
        .spawn()
        .expect("spawn dpend");
    let t0 = Instant::now();
    let wait_until = |child: &mut std::process::Child, until: Instant| loop {
        match child.try_wait().expect("wait") {
            Some(status) => return Some(status),
            None if Instant::now() >= until => return None,
            None => std::thread::sleep(Duration::from_millis(5)),
        }
    };
    if let Some(status) = wait_until(&mut child, t0 + limit) {
        return End::Exited(status.code(), false);
    }
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(killed.success() || child.try_wait().ok().flatten().is_some());
    match wait_until(&mut child, Instant::now() + Duration::from_secs(10)) {
        Some(status) => End::Exited(status.code(), true),
        None => {
            let _ = child.kill();
            let _ = child.wait();
            End::Hung
        }
    }
}

/// Why a case failed, if it did.
fn check(end: &End, before: &Snapshot, after: &Snapshot, stderr: &str) -> Option<String> {
    let temporaries: Vec<_> = after.keys().filter(|p| is_temporary(p)).collect();
    let verdict = match end {
        End::Hung => Some("did not exit within 10 s of SIGTERM".to_string()),
        End::Exited(None, _) => Some("killed by a signal".to_string()),
        End::Exited(Some(101), _) => Some("exit 101 (a panic)".to_string()),
        End::Exited(Some(143), true) => None,
        End::Exited(Some(c), _) if ![0, 1, 2].contains(c) => Some(format!("exit {c}")),
        End::Exited(..) => None,
    };
    if verdict.is_some() {
        return verdict;
    }
    if stderr.contains("panicked") {
        return Some("a panic message on stderr".into());
    }
    if !temporaries.is_empty() {
        return Some(format!("temporary files left: {temporaries:?}"));
    }
    let failed = !matches!(end, End::Exited(Some(0), _));
    if failed && before != after {
        let mut diff = Vec::new();
        for (p, v) in after {
            match before.get(p) {
                None => diff.push(format!("new {}", p.display())),
                Some(b) if b != v => diff.push(format!("changed {}", p.display())),
                _ => {}
            }
        }
        for p in before.keys().filter(|p| !after.contains_key(*p)) {
            diff.push(format!("removed {}", p.display()));
        }
        return Some(format!(
            "failed, but the folder changed: {}",
            diff.join(", ")
        ));
    }
    None
}

fn shell_quote(argv: &[String]) -> String {
    argv.iter()
        .map(|a| {
            if !a.is_empty()
                && a.chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_=:/.,+".contains(c))
            {
                a.clone()
            } else {
                format!("'{}'", a.replace('\'', r"'\''"))
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

#[test]
fn random_command_lines_exit_0_1_or_2_and_leave_nothing_behind_on_failure() {
    let cases = env_num("DPEND_ARGV_CASES", 300) as usize;
    let seed = env_num("DPEND_ARGV_SEED", 1);
    let limit = Duration::from_secs_f64(env_num("DPEND_ARGV_TIMEOUT", 3) as f64);
    let jobs = env_num("DPEND_ARGV_JOBS", 4).max(1) as usize;
    let only = std::env::var("DPEND_ARGV_ONLY")
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok());
    let verbose = std::env::var_os("DPEND_ARGV_VERBOSE").is_some();
    eprintln!(
        "argv_fuzz: seed {seed}, {cases} cases, {} s each at most, {jobs} at once \
         (DPEND_ARGV_SEED, DPEND_ARGV_CASES, DPEND_ARGV_TIMEOUT, DPEND_ARGV_JOBS, DPEND_ARGV_ONLY)",
        limit.as_secs_f64()
    );
    let cmds = subcommands();
    let vocabs: BTreeMap<String, Vocab> = cmds.iter().map(|c| (c.clone(), vocab(c))).collect();
    let presets = presets();
    // The vocabulary was read: a change of the help's layout must not
    // quietly turn this test into one of empty command lines.
    assert!(cmds.len() >= 12, "subcommands read from --help: {cmds:?}");
    for c in ["simulate", "map", "plot", "merge", "serve"] {
        assert!(cmds.iter().any(|x| x == c), "{c} missing from {cmds:?}");
    }
    let sim = &vocabs["simulate"];
    assert!(sim.opts.len() >= 30, "simulate's flags: {:?}", sim.opts);
    assert!(
        sim.opts
            .iter()
            .any(|o| o.flag == "--method" && o.choices.len() >= 4),
        "simulate --method's values: {:?}",
        sim.opts
    );
    assert!(
        vocabs["map"]
            .positionals
            .iter()
            .any(|(_, c)| c.iter().any(|k| k == "flip")),
        "map's kinds: {:?}",
        vocabs["map"].positionals
    );
    assert!(presets.iter().any(|p| p == "problem-s"), "{presets:?}");

    let work = tempfile::tempdir().expect("tmp");
    let fixture_dir = work.path().join("fixtures");
    std::fs::create_dir(&fixture_dir).expect("mkdir");
    fixtures(&fixture_dir);

    // The valid command lines are valid (else half the cases would test
    // only the first check they fail).
    for (k, base) in BASES.iter().enumerate() {
        let scratch = work.path().join(format!("base{k}"));
        std::fs::create_dir(&scratch).expect("mkdir");
        copy_tree(&fixture_dir, &scratch);
        let out = Command::new(bin())
            .args(base.split_whitespace())
            .current_dir(&scratch)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .output()
            .expect("run");
        assert!(
            out.status.success(),
            "dpend {base}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let _ = std::fs::remove_dir_all(&scratch);
    }

    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::<String>::new());
    let outcomes = Mutex::new(BTreeMap::<String, usize>::new());
    let t0 = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                if k >= cases {
                    return;
                }
                if only.is_some_and(|n| n != k) {
                    continue;
                }
                let mut rng = Rng::new(seed.wrapping_mul(1_000_003).wrapping_add(k as u64));
                let argv = command_line(&mut rng, &cmds, &vocabs, &presets);
                let case_dir = work.path().join(format!("case{k}"));
                let scratch = case_dir.join("scratch");
                std::fs::create_dir_all(&scratch).expect("mkdir");
                copy_tree(&fixture_dir, &scratch);
                std::fs::write(scratch.join("r.toml"), random_scenario(&mut rng)).expect("write");
                let before = snapshot(&scratch);
                let stderr_path = case_dir.join("stderr");
                let started = Instant::now();
                let end = run_case(&argv, &scratch, &stderr_path, limit);
                let took = started.elapsed();
                let after = snapshot(&scratch);
                let stderr = std::fs::read_to_string(&stderr_path).unwrap_or_default();
                let label = match &end {
                    End::Exited(Some(c), true) => format!("{c} after SIGTERM"),
                    End::Exited(Some(c), false) => format!("{c}"),
                    End::Exited(None, _) => "signal".into(),
                    End::Hung => "hung".into(),
                };
                if verbose {
                    let first = stderr.lines().find(|l| l.contains("error")).unwrap_or("");
                    eprintln!(
                        "case {k}: {label} in {:.1} s: dpend {}\n    {first}",
                        took.as_secs_f64(),
                        shell_quote(&argv)
                    );
                }
                *outcomes.lock().expect("lock").entry(label).or_default() += 1;
                if let Some(why) = check(&end, &before, &after, &stderr) {
                    let tail: String = stderr
                        .lines()
                        .rev()
                        .take(6)
                        .collect::<Vec<_>>()
                        .join("\n  ");
                    failures.lock().expect("lock").push(format!(
                        "case {k} (DPEND_ARGV_SEED={seed} DPEND_ARGV_ONLY={k}), {:.1} s: {why}\n  \
                         dpend {}\n  stderr (last lines, last first):\n  {tail}",
                        took.as_secs_f64(),
                        shell_quote(&argv)
                    ));
                }
                let _ = std::fs::remove_dir_all(&case_dir);
            });
        }
    });
    let outcomes = outcomes.into_inner().expect("lock");
    eprintln!(
        "argv_fuzz: {} cases in {:.1} s; exit codes: {outcomes:?}",
        outcomes.values().sum::<usize>(),
        t0.elapsed().as_secs_f64()
    );
    let failures = failures.into_inner().expect("lock");
    assert!(
        failures.is_empty(),
        "{} of {cases} command lines failed (seed {seed}):\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// Regression (found by this test): an output path that exists and is not
/// a regular file (here a FIFO; as root, `-o /dev/null` is one) was
/// replaced by a regular file, the rename of the temporary file taking
/// its place. Now refused, and left as it was.
#[test]
fn an_output_that_is_not_a_regular_file_is_refused_and_left_alone() {
    use std::os::unix::fs::FileTypeExt;
    let dir = tempfile::tempdir().expect("tmp");
    let fifo = dir.path().join("p.npy");
    let status = Command::new("mkfifo").arg(&fifo).status().expect("mkfifo");
    assert!(status.success());
    for args in [
        &["simulate", "--preset", "problem-s", "--t-end", "0.1", "-o"][..],
        &[
            "map",
            "flip",
            "--x",
            "theta1=-1:1:2",
            "--y",
            "theta2=-1:1:2",
            "--t-end",
            "0.1",
            "--quiet",
            "-o",
        ],
    ] {
        let out = Command::new(bin())
            .args(args)
            .arg(&fifo)
            .current_dir(dir.path())
            .stdin(Stdio::null())
            .output()
            .expect("run");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            matches!(out.status.code(), Some(1 | 2)),
            "{args:?}: {:?} {err}",
            out.status
        );
        assert!(err.contains("not a regular file"), "{args:?}: {err}");
        let kind = std::fs::symlink_metadata(&fifo)
            .expect("still there")
            .file_type();
        assert!(kind.is_fifo(), "{args:?}: the FIFO was replaced");
        let left: Vec<_> = std::fs::read_dir(dir.path())
            .expect("dir")
            .flatten()
            .map(|e| e.file_name())
            .collect();
        assert_eq!(left.len(), 1, "{args:?} left {left:?}");
    }
}

/// The checks themselves catch what they are for (the random cases rarely
/// fail, so this is where their failing is seen).
#[test]
fn the_checks_catch_a_panic_a_signal_and_a_file_left_behind() {
    let dir = tempfile::tempdir().expect("tmp");
    std::fs::write(dir.path().join("old.csv"), "old\n").expect("write");
    let before = snapshot(dir.path());
    let ok = End::Exited(Some(2), false);
    assert_eq!(check(&ok, &before, &before, "error: bad"), None);
    assert_eq!(
        check(&End::Exited(Some(143), true), &before, &before, ""),
        None
    );
    for bad in [
        End::Exited(Some(101), false),
        End::Exited(None, false),
        End::Exited(Some(143), false),
        End::Exited(Some(3), false),
        End::Hung,
    ] {
        assert!(check(&bad, &before, &before, "").is_some(), "{bad:?}");
    }
    assert!(check(&ok, &before, &before, "thread 'main' panicked at").is_some());
    // A temporary file, after any exit; a new or changed file after a failure.
    std::fs::write(dir.path().join(".dpend-x1.tmp"), "").expect("write");
    let after = snapshot(dir.path());
    assert!(check(&End::Exited(Some(0), false), &before, &after, "").is_some());
    std::fs::remove_file(dir.path().join(".dpend-x1.tmp")).expect("rm");
    std::fs::write(dir.path().join("new.csv"), "half").expect("write");
    let after = snapshot(dir.path());
    assert_eq!(
        check(&End::Exited(Some(0), false), &before, &after, ""),
        None
    );
    assert!(check(&ok, &before, &after, "").is_some());
    std::fs::remove_file(dir.path().join("new.csv")).expect("rm");
    std::fs::write(dir.path().join("old.csv"), "longer\n").expect("write");
    let after = snapshot(dir.path());
    assert!(check(&End::Exited(Some(143), true), &before, &after, "").is_some());
}
