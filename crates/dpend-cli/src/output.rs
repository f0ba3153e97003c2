//! Writing samples: one exporter per format, streaming row by row.

use dpend::models::Pendulum;
use std::io::{self, Write};

/// The columns of every `simulate` row.
pub const COLUMNS: [&str; 12] = [
    "t", "theta1", "theta2", "omega1", "omega2", "p1", "p2", "x1", "y1", "x2", "y2", "energy",
];

/// One output row from a canonical state.
pub fn row(p: &Pendulum, t: f64, y: &[f64; 4]) -> [f64; 12] {
    let [w1, w2] = p.velocities(y);
    let pos = p.positions(y);
    let e = p.energy(y).total;
    [
        t,
        y[0],
        y[1],
        w1,
        w2,
        y[2],
        y[3],
        pos.elbow[0],
        pos.elbow[1],
        pos.tip[0],
        pos.tip[1],
        e,
    ]
}

/// Shortest round-trip text of a float (`ryu`), with `NaN`/`inf` spelled out.
fn num(buf: &mut ryu::Buffer, v: f64) -> &str {
    if v.is_finite() {
        buf.format_finite(v)
    } else if v.is_nan() {
        "NaN"
    } else if v > 0.0 {
        "inf"
    } else {
        "-inf"
    }
}

/// A streaming writer of sample rows.
pub trait Exporter {
    /// Before the first row: the run's metadata and the column names.
    fn begin(&mut self, meta: &serde_json::Value, columns: &[&str]) -> io::Result<()>;
    /// One row (as many values as columns).
    fn row(&mut self, r: &[f64]) -> io::Result<()>;
    /// After the last row, with the run's summary.
    fn end(&mut self, summary: &serde_json::Value) -> io::Result<()>;
    /// Instead of [`Exporter::end`] when the run failed after `begin`: end
    /// the output cleanly, saying that the run failed, where and why (a
    /// reader of stdout, which cannot take back the rows it has seen, must
    /// not mistake them for a finished run).
    fn fail(&mut self, message: &str, t_last: Option<f64>) -> io::Result<()>;
}

fn failure_text(message: &str, t_last: Option<f64>) -> String {
    let flat = message.replace(['\n', '\r'], " ");
    match t_last {
        Some(t) => format!("run failed after the sample at t = {t}: {flat}"),
        None => format!("run failed before the first sample: {flat}"),
    }
}

/// CSV with a header row.
pub struct Csv<W: Write> {
    out: W,
    buf: ryu::Buffer,
}

impl<W: Write> Csv<W> {
    /// Write CSV to `out`.
    pub fn new(out: W) -> Self {
        Self {
            out,
            buf: ryu::Buffer::new(),
        }
    }
}

impl<W: Write> Exporter for Csv<W> {
    fn begin(&mut self, _meta: &serde_json::Value, columns: &[&str]) -> io::Result<()> {
        writeln!(self.out, "{}", columns.join(","))
    }
    fn row(&mut self, r: &[f64]) -> io::Result<()> {
        for (k, v) in r.iter().enumerate() {
            if k > 0 {
                self.out.write_all(b",")?;
            }
            self.out.write_all(num(&mut self.buf, *v).as_bytes())?;
        }
        self.out.write_all(b"\n")
    }
    fn end(&mut self, _summary: &serde_json::Value) -> io::Result<()> {
        self.out.flush()
    }
    fn fail(&mut self, message: &str, t_last: Option<f64>) -> io::Result<()> {
        // A comment line: CSV readers stop or skip there (pandas `comment="#"`),
        // and a reader that parses every line fails on it instead of
        // silently taking a truncated series.
        writeln!(self.out, "# dpend: {}", failure_text(message, t_last))?;
        self.out.flush()
    }
}

/// One JSON object: `{"meta": ..., "columns": [...], "rows": [[...], ...], "summary": ...}`,
/// written incrementally so memory stays constant.
pub struct Json<W: Write> {
    out: W,
    buf: ryu::Buffer,
    first: bool,
}

impl<W: Write> Json<W> {
    /// Write JSON to `out`.
    pub fn new(out: W) -> Self {
        Self {
            out,
            buf: ryu::Buffer::new(),
            first: true,
        }
    }
}

impl<W: Write> Exporter for Json<W> {
    fn begin(&mut self, meta: &serde_json::Value, columns: &[&str]) -> io::Result<()> {
        write!(
            self.out,
            "{{\"meta\":{meta},\"columns\":{},\"rows\":[",
            serde_json::json!(columns)
        )
    }
    fn row(&mut self, r: &[f64]) -> io::Result<()> {
        self.out
            .write_all(if self.first { b"\n[" } else { b",\n[" })?;
        self.first = false;
        for (k, v) in r.iter().enumerate() {
            if k > 0 {
                self.out.write_all(b",")?;
            }
            // JSON has no NaN or infinity: write null.
            if v.is_finite() {
                self.out.write_all(num(&mut self.buf, *v).as_bytes())?;
            } else {
                self.out.write_all(b"null")?;
            }
        }
        self.out.write_all(b"]")
    }
    fn end(&mut self, summary: &serde_json::Value) -> io::Result<()> {
        writeln!(self.out, "\n],\"summary\":{summary}}}")?;
        self.out.flush()
    }
    fn fail(&mut self, message: &str, t_last: Option<f64>) -> io::Result<()> {
        // Still one valid JSON document, whose "error" says the rows stop early.
        let err = serde_json::json!({"failed": true, "message": failure_text(message, t_last),
            "t_last_sample": t_last});
        writeln!(self.out, "\n],\"error\":{err}}}")?;
        self.out.flush()
    }
}

/// Run `f` with an exporter of `format` writing to stdout, or to `path`
/// through a temporary file beside it that is renamed into place only when
/// `f` succeeds: the file is written whole or not at all.
///
/// # Errors
/// `f`'s error, or an I/O error naming the file.
pub fn with_exporter<T>(
    format: crate::args::Format,
    path: Option<&std::path::Path>,
    f: impl FnOnce(&mut dyn Exporter) -> anyhow::Result<T>,
) -> anyhow::Result<T> {
    use crate::args::Format;
    use std::io::BufWriter;
    match path {
        None => {
            let stdout = io::stdout();
            let w = BufWriter::with_capacity(1 << 16, stdout.lock());
            match format {
                Format::Csv => f(&mut Csv::new(w)),
                Format::Json => f(&mut Json::new(w)),
            }
        }
        Some(path) => {
            let staged = Staged::new(path)?;
            let w = BufWriter::with_capacity(1 << 16, staged.file());
            let res = match format {
                Format::Csv => f(&mut Csv::new(w)),
                Format::Json => f(&mut Json::new(w)),
            }?;
            staged.commit()?;
            Ok(res)
        }
    }
}

/// A file written whole or not at all: the bytes go to a temporary file
/// beside `path`, which [`Staged::commit`] renames into place (dropping a
/// `Staged` without committing removes the temporary file and leaves `path`
/// as it was, even when `path` is also being read, as `dpend merge` may).
pub struct Staged {
    path: std::path::PathBuf,
    tmp: tempfile::NamedTempFile,
    /// Removal of `tmp` on SIGINT/SIGTERM (`crate::signals`).
    _ticket: crate::signals::Ticket,
}

impl Staged {
    /// Start writing `path`.
    ///
    /// # Errors
    /// An I/O error naming the folder when no file can be created there.
    pub fn new(path: &std::path::Path) -> anyhow::Result<Self> {
        use anyhow::Context;
        if path.is_dir() {
            anyhow::bail!("{} is a directory", path.display());
        }
        // The rename would replace a device, FIFO or socket with a regular
        // file (as root, `-o /dev/null` would replace /dev/null itself).
        if std::fs::metadata(path).is_ok_and(|m| !m.is_file()) {
            anyhow::bail!(
                "{} is not a regular file (a device, FIFO or socket): dpend writes a file \
                 through a temporary file renamed into place, which would replace it; name a \
                 regular file, or leave the output flag out to write to stdout (where the \
                 command can)",
                path.display()
            );
        }
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => std::path::PathBuf::from("."),
        };
        let mut builder = tempfile::Builder::new();
        // A finished file gets the mode every other tool gives a new file:
        // 0666 less the umask (0644 under umask 022), not the private 0600
        // of a temporary file.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            builder.permissions(std::fs::Permissions::from_mode(0o666));
        }
        let tmp = builder
            .prefix(".dpend-")
            .suffix(".tmp")
            .tempfile_in(&dir)
            .with_context(|| format!("cannot create a file in {}", dir.display()))?;
        Ok(Staged {
            path: path.to_path_buf(),
            _ticket: crate::signals::register(tmp.path()),
            tmp,
        })
    }

    /// The temporary file, to write to.
    pub fn file(&self) -> &std::fs::File {
        self.tmp.as_file()
    }

    /// The temporary file's path (to read back what was written).
    pub fn tmp_path(&self) -> &std::path::Path {
        self.tmp.path()
    }

    /// Rename the finished file into place.
    ///
    /// # Errors
    /// An I/O error naming the file.
    pub fn commit(self) -> anyhow::Result<()> {
        use anyhow::Context;
        self.tmp.as_file().sync_all().ok();
        let _hold = crate::signals::hold();
        let path = self.path;
        self.tmp
            .persist(&path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        Ok(())
    }
}

/// Commit `files` together: all are renamed into place, or, when one
/// cannot be, none (those already renamed are taken back and the files they
/// replaced restored), so an NPY, its side file and its picture are one unit.
///
/// # Errors
/// An I/O error naming the file that could not be written.
pub fn commit_all(files: Vec<Staged>) -> anyhow::Result<()> {
    use anyhow::Context;
    struct StagedParts {
        tmp: tempfile::NamedTempFile,
    }
    /// A file renamed into place, and the one it replaced, set aside.
    struct Done {
        path: std::path::PathBuf,
        old: Option<tempfile::TempPath>,
    }
    fn undo(done: Vec<Done>) {
        for d in done.into_iter().rev() {
            match &d.old {
                Some(old) => {
                    let _ = std::fs::rename(old, &d.path);
                }
                None => {
                    let _ = std::fs::remove_file(&d.path);
                }
            }
        }
    }
    for f in &files {
        f.tmp.as_file().sync_all().ok();
    }
    // The tickets outlive the hold (dropping one takes the lock it holds).
    let mut tickets = Vec::with_capacity(files.len());
    let _hold = crate::signals::hold();
    let mut done: Vec<Done> = Vec::new();
    for f in files {
        let Staged { path, tmp, _ticket } = f;
        tickets.push(_ticket);
        let f = StagedParts { tmp };
        let step = (|| -> anyhow::Result<Done> {
            // Set the file being replaced aside, to restore it on failure.
            let old = if path.is_file() {
                let dir = f
                    .tmp
                    .path()
                    .parent()
                    .unwrap_or(std::path::Path::new("."))
                    .to_path_buf();
                let aside = tempfile::Builder::new()
                    .prefix(".dpend-old")
                    .tempfile_in(&dir)?
                    .into_temp_path();
                std::fs::rename(&path, &aside)?;
                Some(aside)
            } else {
                None
            };
            if let Err(e) = f.tmp.persist(&path) {
                if let Some(old) = &old {
                    let _ = std::fs::rename(old, &path);
                }
                return Err(e.error.into());
            }
            Ok(Done {
                path: path.clone(),
                old,
            })
        })()
        .with_context(|| format!("cannot write {}", path.display()));
        match step {
            Ok(d) => done.push(d),
            Err(e) => {
                undo(done);
                return Err(e);
            }
        }
    }
    // Every file is in place: the replaced ones go (dropping their TempPath).
    drop(done);
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn staged(path: &std::path::Path, text: &str) -> Staged {
        let s = Staged::new(path).unwrap();
        s.file().write_all(text.as_bytes()).unwrap();
        s
    }

    #[test]
    fn commit_all_writes_every_file() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.npy"), dir.path().join("a.json"));
        std::fs::write(&a, "old a").unwrap();
        commit_all(vec![staged(&a, "new a"), staged(&b, "new b")]).unwrap();
        assert_eq!(std::fs::read_to_string(&a).unwrap(), "new a");
        assert_eq!(std::fs::read_to_string(&b).unwrap(), "new b");
        // Nothing else is left in the folder (no temporary or set-aside file).
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }

    /// One file that cannot be renamed into place: none is, and the files
    /// that were there are as they were.
    #[test]
    fn commit_all_is_all_or_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let (a, b, c) = (d.join("a.npy"), d.join("a.json"), d.join("a.png"));
        std::fs::write(&a, "old a").unwrap();
        let files = vec![
            staged(&a, "new a"),
            staged(&b, "new b"),
            staged(&c, "new c"),
        ];
        // The picture's path turns into a non-empty folder after staging: its
        // rename fails, after the NPY and the side file were renamed.
        std::fs::create_dir(&c).unwrap();
        std::fs::write(c.join("x"), "x").unwrap();
        let err = commit_all(files).unwrap_err();
        assert!(format!("{err:#}").contains("a.png"), "{err:#}");
        assert_eq!(std::fs::read_to_string(&a).unwrap(), "old a");
        assert!(!b.exists());
        assert!(c.join("x").exists());
        let mut left: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(left, ["a.npy", "a.png"]);
    }

    #[test]
    fn a_directory_is_not_staged() {
        let dir = tempfile::tempdir().unwrap();
        let err = Staged::new(dir.path()).err().unwrap();
        assert!(format!("{err}").contains("is a directory"), "{err}");
    }
}
