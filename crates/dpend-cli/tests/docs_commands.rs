//! Every command line in README.md and docs/*.md runs as written.
//!
//! The commands are the lines of the `sh` (or unlabelled) fenced blocks and
//! of the indented code blocks that start with a command (`dpend`, `cargo`,
//! `scripts/…`, `python3`, or environment assignments before one), with `\`
//! continuations joined. Each runs under `bash -c` in a scratch folder that
//! holds the repository's `examples/`, `scripts/` and `data/` (the rig
//! recordings of docs/rig.md and docs/identification.md), with the `dpend` this
//! test was built with first on PATH, and must exit 0 (or the code a
//! trailing `# exit N` comment names).
//!
//! Shrinking: a documented benchmark is run as written but smaller (the
//! rules are [`shrink`]'s: grids of more than 16 points per axis become 16,
//! end times over 200 s become 200 s (20 s for the members of a map),
//! crossings over 50 become 50, an animation is 2 s at 10 frames per
//! second), so
//! that the whole set runs in a debug build in a few minutes; `dpend serve`
//! runs on a free port until it prints its address. `cargo test
//! --workspace` is this test's own command and is not run again from here.
//!
//! The commands that build release binaries or run the peers' benchmarks
//! (`cargo run --release --example`, `cargo bench`, `scripts/bench-*.sh`)
//! take many minutes and install the peers (Boost, SciPy): they run in
//! `documented_builds_and_benchmarks_run`, which is `#[ignore]`d with that
//! reason in a plain `cargo test`; run it with `cargo test -p dpend-cli
//! --test docs_commands -- --ignored` (`.ci/run` does not, to keep CI free
//! of the peers' installs).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("repository root")
}

/// One documented command: where it is, and its text.
#[derive(Debug, Clone)]
struct Documented {
    file: String,
    line: usize,
    text: String,
}

fn starts_like_a_command(s: &str) -> bool {
    let mut rest = s;
    // Leading environment assignments: NAME=value ...
    while let Some((word, tail)) = rest.split_once(' ') {
        let is_assign = word.split_once('=').is_some_and(|(k, _)| {
            !k.is_empty() && k.chars().all(|c| c.is_ascii_uppercase() || c == '_')
        });
        if !is_assign {
            break;
        }
        rest = tail.trim_start();
    }
    [
        "dpend ", "cargo ", "scripts/", "e2e/", "python3 ", "./", ".venv/",
    ]
    .iter()
    .any(|p| rest.starts_with(p))
        || rest == "dpend"
}

/// The documented commands of one Markdown text.
fn commands_of(file: &str, text: &str) -> Vec<Documented> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut fence: Option<String> = None;
    let mut i = 0;
    while i < lines.len() {
        let l = lines[i];
        if let Some(lang) = l.strip_prefix("```") {
            fence = match fence {
                None => Some(lang.trim().to_string()),
                Some(_) => None,
            };
            i += 1;
            continue;
        }
        let candidate = match &fence {
            Some(lang) if ["sh", "bash", "console", ""].contains(&lang.as_str()) => Some(l),
            Some(_) => None,
            None => {
                let prev_blank_or_code =
                    i == 0 || lines[i - 1].trim().is_empty() || lines[i - 1].starts_with("    ");
                (l.starts_with("    ") && prev_blank_or_code).then(|| &l[4..])
            }
        };
        let start = i + 1;
        if let Some(c) = candidate {
            let mut s = c.trim().to_string();
            while s.ends_with('\\') && i + 1 < lines.len() {
                i += 1;
                s.pop();
                s.truncate(s.trim_end().len());
                s.push(' ');
                s.push_str(lines[i].trim());
            }
            let s = s.trim_start_matches("$ ").to_string();
            if starts_like_a_command(&s) {
                out.push(Documented {
                    file: file.to_string(),
                    line: start,
                    text: s,
                });
            }
        }
        i += 1;
    }
    out
}

fn documented() -> Vec<Documented> {
    let root = root();
    let mut files = vec![root.join("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .expect("docs/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    docs.sort();
    files.extend(docs);
    let mut all = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f).expect("read");
        let name = f
            .strip_prefix(&root)
            .unwrap_or(&f)
            .to_string_lossy()
            .into_owned();
        all.extend(commands_of(&name, &text));
    }
    all
}

/// The command without its trailing `# comment` (outside quotes).
fn without_comment(s: &str) -> (String, Option<String>) {
    let (mut single, mut double) = (false, false);
    let b = s.as_bytes();
    for (k, &c) in b.iter().enumerate() {
        match c {
            b'\'' if !double => single = !single,
            b'"' if !single => double = !double,
            b'#' if !single && !double && (k == 0 || b[k - 1] == b' ') => {
                return (
                    s[..k].trim_end().to_string(),
                    Some(s[k + 1..].trim().to_string()),
                );
            }
            _ => {}
        }
    }
    (s.trim_end().to_string(), None)
}

/// Make a documented command small enough for a debug build, keeping what
/// it does: grids of at most 16 points per axis, at most 200 s of simulated
/// time (20 s per member of a `dpend map`, 50 crossings), an animation of 2 s
/// (10 frames per second).
fn shrink(cmd: &str) -> String {
    let is_map = cmd.contains("dpend map ");
    let t_cap = if is_map { 20.0 } else { 200.0 };
    let mut out: Vec<String> = Vec::new();
    let words: Vec<&str> = cmd.split(' ').collect();
    let mut k = 0;
    while k < words.len() {
        let w = words[k];
        let next_num = words.get(k + 1).and_then(|v| v.parse::<f64>().ok());
        let cap = match w {
            "--t-end" => Some(t_cap),
            "--crossings" | "--max-crossings" => Some(50.0),
            "--duration" if cmd.contains("dpend animate") => Some(2.0),
            "--fps" if cmd.contains("dpend animate") => Some(10.0),
            _ => None,
        };
        if let (Some(cap), Some(v)) = (cap, next_num) {
            out.push(w.into());
            out.push(if v > cap {
                cap.to_string()
            } else {
                words[k + 1].to_string()
            });
            k += 2;
            continue;
        }
        // --x theta1=-180:180:1024 and --seed-angle -3:3:20: the count.
        let parts: Vec<&str> = w.rsplitn(2, ':').collect();
        let grid = match (
            parts.first().and_then(|n| n.parse::<u64>().ok()),
            parts.get(1),
        ) {
            (Some(n), Some(head)) if n > 16 && head.contains(':') => format!("{head}:16"),
            _ => w.to_string(),
        };
        out.push(grid);
        k += 1;
    }
    // A map's default end time (10 s, or 1000 for `map poincare`) is capped
    // too, and an animation is 2 s at 10 frames per second unless it says.
    let mut s = out.join(" ");
    // A fixed-energy Poincaré map runs to t = 10000 by default.
    if s.contains(" --energy ") && !s.contains("--t-end") && !s.contains("dpend map") {
        s = s.replacen(" poincare ", " poincare --t-end 200 ", 1);
    }
    if s.contains("dpend animate") {
        for (flag, v) in [("--duration", "2"), ("--fps", "10")] {
            if !s.contains(flag) {
                s = s.replacen("dpend animate", &format!("dpend animate {flag} {v}"), 1);
            }
        }
    }
    if is_map
        && !s.contains("--t-end")
        && !s.contains(" merge ")
        && s.contains("dpend map poincare")
    {
        s.replacen("dpend map poincare", "dpend map poincare --t-end 20", 1)
    } else {
        s
    }
}

/// A scratch folder with the repository's inputs and a PATH with this
/// build's `dpend` first.
fn scratch() -> (tempfile::TempDir, String) {
    let dir = tempfile::tempdir().expect("scratch");
    let root = root();
    #[cfg(unix)]
    for name in ["examples", "scripts", "e2e"] {
        std::os::unix::fs::symlink(root.join(name), dir.path().join(name)).expect("link");
    }
    // The rig's recordings (docs/rig.md), copied: a command that writes
    // beside them must not write into the repository.
    copy_dir(&root.join("data"), &dir.path().join("data"));
    let bin = assert_cmd::cargo::cargo_bin("dpend");
    let bindir = bin.parent().expect("bin dir").to_path_buf();
    let path = format!(
        "{}:{}",
        bindir.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    (dir, path)
}

/// Copy the folder `from` to `to`, recursively.
fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("create the copy");
    for e in std::fs::read_dir(from).expect("read the folder") {
        let e = e.expect("entry");
        let target = to.join(e.file_name());
        if e.file_type().expect("file type").is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), &target).expect("copy");
        }
    }
}

/// Run `cmd` in `dir` under bash with `path`; the exit code, or None on
/// timeout (the process group is killed).
fn run(cmd: &str, dir: &Path, path: &str, limit: Duration) -> (Option<i32>, String) {
    let mut child = Command::new("bash")
        .arg("-c")
        .arg(cmd)
        .current_dir(dir)
        .env("PATH", path)
        // The one documented job script (docs/ensembles.md) is an array job.
        .env("SLURM_ARRAY_TASK_ID", "1")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("bash");
    let t0 = Instant::now();
    loop {
        if let Ok(Some(st)) = child.try_wait() {
            let mut err = String::new();
            if let Some(mut e) = child.stderr.take() {
                use std::io::Read;
                let _ = e.read_to_string(&mut err);
            }
            return (st.code(), err);
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return (None, String::new());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// `dpend serve …`: on a free port, until it prints the address.
fn serve_starts(cmd: &str, dir: &Path, path: &str) -> Result<(), String> {
    let cmd = format!("{cmd} --port 0");
    let mut child = Command::new("bash")
        .arg("-c")
        .arg(format!("exec {cmd}"))
        .current_dir(dir)
        .env("PATH", path)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| e.to_string())?;
    let stdout = child.stdout.take().ok_or("no stdout")?;
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        use std::io::BufRead;
        for line in std::io::BufReader::new(stdout)
            .lines()
            .map_while(Result::ok)
        {
            if line.contains("http://") {
                let _ = tx.send(line);
                return;
            }
        }
    });
    let got = rx.recv_timeout(Duration::from_secs(20));
    let _ = child.kill();
    let _ = child.wait();
    got.map(|_| ())
        .map_err(|_| format!("`{cmd}` printed no address"))
}

/// What a documented command needs: run here, in the ignored test, or not
/// at all (with the reason).
enum Kind {
    Here(String),
    Slow(String),
    Skip(&'static str),
}

fn kind_of(doc: &Documented) -> Kind {
    let (cmd, _) = without_comment(&doc.text);
    if cmd == "cargo test --workspace" {
        return Kind::Skip("this test's own command");
    }
    // `cargo run --release -p dpend-cli -- ARGS` is `dpend ARGS` (the README
    // says so); the build it implies is the one this test runs on.
    let cmd = cmd.replace("cargo run --release -p dpend-cli -- ", "dpend ");
    if is_python_package_command(&cmd) {
        return Kind::Skip("the Python package's: .ci/run runs it as written");
    }
    if cmd.contains("cargo ")
        || cmd.contains("scripts/bench-")
        || cmd.contains("scripts/check-doc-links")
        || cmd.contains("e2e/run.sh")
    {
        return Kind::Slow(cmd);
    }
    Kind::Here(shrink(&cmd))
}

/// The Python package's commands (its install into `.venv`, its tests and
/// benchmarks) need the package built from `python/`: `.ci/run` runs them,
/// as written, from the repository root.
fn is_python_package_command(cmd: &str) -> bool {
    cmd.contains("./python") || cmd.contains("python/") || cmd.contains(".venv/")
}

#[test]
fn ci_runs_the_documented_python_commands() {
    let ci = std::fs::read_to_string(root().join(".ci/run")).expect(".ci/run");
    let ci_lines: Vec<&str> = ci.lines().map(str::trim).collect();
    let mut n = 0;
    for d in documented() {
        let (cmd, _) = without_comment(&d.text);
        if is_python_package_command(&cmd) {
            n += 1;
            assert!(
                ci_lines.contains(&cmd.as_str()),
                "{}:{}: `{cmd}` is not a line of .ci/run (the Python package's documented commands run there as written)",
                d.file,
                d.line
            );
        }
    }
    assert!(
        n >= 2,
        "the README documents the Python package's install and tests"
    );
}

fn expected_code(doc: &Documented) -> i32 {
    without_comment(&doc.text)
        .1
        .and_then(|c| c.strip_prefix("exit ").and_then(|n| n.trim().parse().ok()))
        .unwrap_or(0)
}

#[test]
fn the_extractor_finds_what_a_reader_sees() {
    let md = "Intro\n\n```sh\ndpend presets   # the list\n# a comment\nls -l\n```\n\n    dpend simulate \\\n      --preset problem-s\n\n```rust\nlet dpend = 1;\n```\n\n    ROUNDS=3 scripts/bench-peers.sh\n";
    let c = commands_of("x.md", md);
    let texts: Vec<&str> = c.iter().map(|d| d.text.as_str()).collect();
    assert_eq!(
        texts,
        [
            "dpend presets   # the list",
            "dpend simulate --preset problem-s",
            "ROUNDS=3 scripts/bench-peers.sh"
        ]
    );
    assert_eq!(c[1].line, 9);
    assert_eq!(
        shrink("dpend map flip --x theta1=-180:180:1024 --y theta2=-3:3:12 --t-end 10000"),
        "dpend map flip --x theta1=-180:180:16 --y theta2=-3:3:12 --t-end 20"
    );
    assert_eq!(
        shrink("dpend poincare --energy 0 -o map.csv"),
        "dpend poincare --t-end 200 --energy 0 -o map.csv"
    );
    assert_eq!(
        without_comment("dpend x --a '#b' # c"),
        ("dpend x --a '#b'".to_string(), Some("c".to_string()))
    );
    // The documents hold many commands: the extraction cannot silently
    // find none.
    assert!(documented().len() > 50);
}

#[test]
fn every_documented_dpend_command_runs() {
    let docs = documented();
    // One file's commands run in order, in one scratch folder (a later line
    // may read what an earlier one wrote); the files run two at a time.
    let mut files: Vec<Vec<Documented>> = Vec::new();
    for d in docs {
        match files.last_mut() {
            Some(f) if f[0].file == d.file => f.push(d),
            _ => files.push(vec![d]),
        }
    }
    let queue = std::sync::Mutex::new(files);
    let ran = std::sync::atomic::AtomicUsize::new(0);
    let failures = std::sync::Mutex::new(Vec::<String>::new());
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| loop {
                let Some(file) = queue.lock().ok().and_then(|mut q| q.pop()) else {
                    return;
                };
                let (dir, path) = scratch();
                for doc in &file {
                    let cmd = match kind_of(doc) {
                        Kind::Here(cmd) => cmd,
                        Kind::Skip(why) => {
                            eprintln!(
                                "   not run  {}:{}  {} ({why})",
                                doc.file, doc.line, doc.text
                            );
                            continue;
                        }
                        Kind::Slow(_) => continue,
                    };
                    ran.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let t0 = Instant::now();
                    let result = if cmd.starts_with("dpend serve") {
                        serve_starts(&cmd, dir.path(), &path)
                    } else {
                        let want = expected_code(doc);
                        match run(&cmd, dir.path(), &path, Duration::from_secs(240)) {
                            (Some(c), _) if c == want => Ok(()),
                            (Some(c), err) => {
                                Err(format!("exit {c} (want {want}): {}", err.trim()))
                            }
                            (None, _) => Err("timed out after 240 s".to_string()),
                        }
                    };
                    eprintln!(
                        "{:>6.1} s  {}:{}  {cmd}",
                        t0.elapsed().as_secs_f64(),
                        doc.file,
                        doc.line
                    );
                    if let Err(e) = result {
                        eprintln!("          FAILED: {e}");
                        if let Ok(mut f) = failures.lock() {
                            f.push(format!("{}:{}: `{cmd}`: {e}", doc.file, doc.line));
                        }
                    }
                }
            });
        }
    });
    let ran = ran.into_inner();
    let failures = failures.into_inner().unwrap_or_default();
    assert!(ran > 50, "only {ran} commands found");
    assert!(
        failures.is_empty(),
        "{} documented commands fail:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
#[ignore = "builds release binaries and installs and runs the peers' benchmarks (many minutes): cargo test -p dpend-cli --test docs_commands -- --ignored"]
fn documented_builds_and_benchmarks_run() {
    let docs = documented();
    let (dir, path) = scratch();
    let root = root();
    let mut failures = Vec::new();
    for doc in &docs {
        let Kind::Slow(cmd) = kind_of(doc) else {
            continue;
        };
        // Benchmarks with their smallest settings; cargo in its own target
        // folder (the one running this test may hold its lock), from the
        // repository root as the documents assume.
        let cmd = format!(
            "export ROUNDS=1 REPEATS=1 SCIPY_REPEATS=1 DPEND_TOLS=1e-8 CARGO_TARGET_DIR={}/target/docs; {}",
            root.display(),
            cmd.replace("ROUNDS=3 ", "").replace("REPEATS=5 ", "")
        );
        let cmd = if cmd.contains("cargo bench") {
            format!("{cmd} -- --warm-up-time 0.01 --measurement-time 0.05 --sample-size 10")
        } else {
            cmd
        };
        let t0 = Instant::now();
        let r = run(&cmd, &root, &path, Duration::from_secs(1200));
        eprintln!(
            "{:>6.1} s  {}:{}  {cmd}",
            t0.elapsed().as_secs_f64(),
            doc.file,
            doc.line
        );
        match r {
            (Some(0), _) => {}
            (c, err) => failures.push(format!(
                "{}:{}: `{cmd}`: {c:?}: {}",
                doc.file,
                doc.line,
                err.lines().rev().take(15).collect::<Vec<_>>().join("\n")
            )),
        }
    }
    drop(dir);
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}
