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
}

impl Staged {
    /// Start writing `path`.
    ///
    /// # Errors
    /// An I/O error naming the folder when no file can be created there.
    pub fn new(path: &std::path::Path) -> anyhow::Result<Self> {
        use anyhow::Context;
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
            tmp,
        })
    }

    /// The temporary file, to write to.
    pub fn file(&self) -> &std::fs::File {
        self.tmp.as_file()
    }

    /// Rename the finished file into place.
    ///
    /// # Errors
    /// An I/O error naming the file.
    pub fn commit(self) -> anyhow::Result<()> {
        use anyhow::Context;
        self.tmp.as_file().sync_all().ok();
        let path = self.path;
        self.tmp
            .persist(&path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        Ok(())
    }
}
