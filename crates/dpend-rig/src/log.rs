//! Measured logs of a rig: CSV with a header row.
//!
//! Two layouts are read:
//!
//! - the acrobot/pendubot platform's: `time, pos_meas1, pos_meas2,
//!   vel_meas1, vel_meas2, pos_filt1, pos_filt2, vel_filt1, vel_filt2,
//!   tau_con1, tau_con2, tau_fric1, tau_fric2, tau_meas1, tau_meas2` (any
//!   order, extra columns allowed);
//! - the plain one: `time, pos1, pos2, vel1, vel2, tau1, tau2`.
//!
//! Times in s, angles in rad (q1 from the downward vertical, q2 relative to
//! link 1, counter-clockwise positive), velocities in rad/s, torques in N m.
//! Every value must be a finite number, time must increase strictly from
//! row to row, and a log needs at least [`MIN_ROWS`] rows; errors name the
//! file, the line and the column.

use crate::error::RigError;
use std::path::Path;

/// The fewest data rows a log may have.
pub const MIN_ROWS: usize = 10;

/// Which layout a log's header has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// `pos_meas1`, `vel_meas1`, `tau_meas1`, `tau_con1`, ...
    Platform,
    /// `pos1`, `vel1`, `tau1`, ...
    Plain,
}

/// Which torque drives a replay or enters a fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TorqueSource {
    /// The torque the motors report (`tau_meas*`; `tau*` in the plain layout).
    #[default]
    Measured,
    /// The commanded torque (`tau_con*`; the platform layout only).
    Commanded,
}

impl TorqueSource {
    /// `measured` or `commanded`.
    pub fn name(self) -> &'static str {
        match self {
            TorqueSource::Measured => "measured",
            TorqueSource::Commanded => "commanded",
        }
    }
}

/// A log as read: its columns by name.
#[derive(Debug, Clone, PartialEq)]
pub struct Log {
    /// The file's path as given (for messages).
    pub file: String,
    /// The header's column names.
    pub names: Vec<String>,
    /// The columns, in header order, each one value per row.
    pub columns: Vec<Vec<f64>>,
    /// The layout the header was recognised as.
    pub layout: Layout,
}

/// The signals a replay or a fit uses, and the columns they came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Signals {
    /// Time stamps, s (strictly increasing).
    pub t: Vec<f64>,
    /// Measured joint angles `q1`, `q2`, rad.
    pub q: [Vec<f64>; 2],
    /// Measured joint velocities, rad/s.
    pub v: [Vec<f64>; 2],
    /// Joint torques, N m.
    pub tau: [Vec<f64>; 2],
    /// The column names used, in the order time, q1, q2, v1, v2, τ1, τ2.
    pub used: [String; 7],
}

impl Log {
    /// Read a log file.
    ///
    /// # Errors
    /// [`RigError::Log`] naming the file (and line and column) for an
    /// unreadable file or anything [`Log::parse`] refuses.
    pub fn read(path: &Path) -> Result<Log, RigError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| RigError::Log {
            file: file.clone(),
            line: None,
            message: format!("cannot read it: {e}"),
        })?;
        Log::parse(&text, &file)
    }

    /// Parse a log's text; `file` names it in errors.
    ///
    /// # Errors
    /// [`RigError::Log`]: no header, a layout neither of the two, a row with
    /// the wrong number of fields, a value that is not a finite number, time
    /// that does not increase, fewer than [`MIN_ROWS`] rows.
    pub fn parse(text: &str, file: &str) -> Result<Log, RigError> {
        let err = |line: Option<usize>, message: String| RigError::Log {
            file: file.to_string(),
            line,
            message,
        };
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
        let Some((hline, header)) = lines.next() else {
            return Err(err(
                None,
                "is empty: expected a header row and data rows".into(),
            ));
        };
        let names: Vec<String> = header.split(',').map(|s| s.trim().to_string()).collect();
        if names.iter().any(|n| n.parse::<f64>().is_ok()) {
            return Err(err(
                Some(hline),
                "has no header row: the first row must name the columns (time, pos_meas1, ... or \
                 time, pos1, pos2, vel1, vel2, tau1, tau2)"
                    .into(),
            ));
        }
        for (i, n) in names.iter().enumerate() {
            if names[..i].contains(n) {
                return Err(err(Some(hline), format!("names the column `{n}` twice")));
            }
        }
        let has = |n: &str| names.iter().any(|x| x == n);
        let layout = if has("pos_meas1") || has("tau_meas1") || has("tau_con1") {
            Layout::Platform
        } else {
            Layout::Plain
        };
        let need: &[&str] = match layout {
            Layout::Platform => &["time", "pos_meas1", "pos_meas2", "vel_meas1", "vel_meas2"],
            Layout::Plain => &["time", "pos1", "pos2", "vel1", "vel2", "tau1", "tau2"],
        };
        let missing: Vec<&str> = need.iter().copied().filter(|n| !has(n)).collect();
        if !missing.is_empty() {
            return Err(err(
                Some(hline),
                format!(
                    "lacks the column{} {} (the header has {}; expected time, pos_meas1, \
                     pos_meas2, vel_meas1, vel_meas2, tau_meas1/2 or tau_con1/2, or the plain \
                     time, pos1, pos2, vel1, vel2, tau1, tau2)",
                    if missing.len() > 1 { "s" } else { "" },
                    missing.join(", "),
                    names.join(", ")
                ),
            ));
        }
        let mut columns = vec![Vec::new(); names.len()];
        let mut fields = Vec::with_capacity(names.len());
        for (line, row) in lines {
            fields.clear();
            fields.extend(row.split(',').map(str::trim));
            if fields.len() != names.len() {
                return Err(err(
                    Some(line),
                    format!(
                        "has {} fields; the header names {}",
                        fields.len(),
                        names.len()
                    ),
                ));
            }
            for (c, f) in fields.iter().enumerate() {
                let v = f.parse::<f64>().ok().filter(|v| v.is_finite());
                let Some(v) = v else {
                    return Err(err(
                        Some(line),
                        format!("column `{}` is {f:?}, not a finite number", names[c]),
                    ));
                };
                columns[c].push(v);
            }
        }
        let ti = names.iter().position(|n| n == "time").unwrap_or(0);
        let n = columns[ti].len();
        if n < MIN_ROWS {
            return Err(err(
                None,
                format!("has {n} data rows; a log needs at least {MIN_ROWS}"),
            ));
        }
        // Data line numbers for messages: recount the non-blank, non-comment lines.
        let data_lines: Vec<usize> = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty() && !l.trim().starts_with('#'))
            .map(|(i, _)| i + 1)
            .skip(1)
            .collect();
        let t = &columns[ti];
        for k in 1..n {
            if t[k] <= t[k - 1] {
                return Err(err(
                    data_lines.get(k).copied(),
                    format!(
                        "time {} does not increase after the previous row's {}: time stamps \
                         must increase strictly",
                        t[k],
                        t[k - 1]
                    ),
                ));
            }
        }
        Ok(Log {
            file: file.to_string(),
            names,
            columns,
            layout,
        })
    }

    /// The column `name`, if the log has it.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }

    /// The number of data rows.
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// True without data rows (never for a parsed log).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Time, angles, velocities and the torques of `source`.
    ///
    /// # Errors
    /// [`RigError::Log`] when the log has no columns for `source`.
    pub fn signals(&self, source: TorqueSource) -> Result<Signals, RigError> {
        let (p, v, tau): (&str, &str, &str) = match (self.layout, source) {
            (Layout::Platform, TorqueSource::Measured) => ("pos_meas", "vel_meas", "tau_meas"),
            (Layout::Platform, TorqueSource::Commanded) => ("pos_meas", "vel_meas", "tau_con"),
            (Layout::Plain, TorqueSource::Measured) => ("pos", "vel", "tau"),
            (Layout::Plain, TorqueSource::Commanded) => {
                return Err(RigError::Log {
                    file: self.file.clone(),
                    line: None,
                    message: "has the plain layout, whose one torque per joint (tau1, tau2) is \
                              taken as measured: use the measured torque"
                        .into(),
                })
            }
        };
        let names = [
            "time".to_string(),
            format!("{p}1"),
            format!("{p}2"),
            format!("{v}1"),
            format!("{v}2"),
            format!("{tau}1"),
            format!("{tau}2"),
        ];
        let mut cols: Vec<Vec<f64>> = Vec::with_capacity(7);
        for n in &names {
            let Some(c) = self.column(n) else {
                return Err(RigError::Log {
                    file: self.file.clone(),
                    line: None,
                    message: format!(
                        "lacks the column `{n}` for the {} torque (the header has {})",
                        source.name(),
                        self.names.join(", ")
                    ),
                });
            };
            cols.push(c.to_vec());
        }
        let mut it = cols.into_iter();
        let mut next = || it.next().unwrap_or_default();
        let t = next();
        let q = [next(), next()];
        let v = [next(), next()];
        let tau = [next(), next()];
        Ok(Signals {
            t,
            q,
            v,
            tau,
            used: names,
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn plain(rows: usize) -> String {
        let mut s = String::from("time,pos1,pos2,vel1,vel2,tau1,tau2\n");
        for k in 0..rows {
            s.push_str(&format!("{},0.1,0.2,0,0,0.5,-0.5\n", k as f64 * 0.002));
        }
        s
    }

    #[test]
    fn reads_both_layouts() {
        let log = Log::parse(&plain(12), "a.csv").unwrap();
        assert_eq!(log.layout, Layout::Plain);
        let s = log.signals(TorqueSource::Measured).unwrap();
        assert_eq!(s.t.len(), 12);
        assert_eq!(s.tau[1][3], -0.5);
        assert_eq!(s.used[5], "tau1");
        assert!(log.signals(TorqueSource::Commanded).is_err());
        let text =
            "time,pos_meas1,pos_meas2,vel_meas1,vel_meas2,tau_con1,tau_con2,tau_meas1,tau_meas2\n"
                .to_string()
                + &(0..10)
                    .map(|k| format!("{k},1,2,3,4,5,6,7,8\n"))
                    .collect::<String>();
        let log = Log::parse(&text, "b.csv").unwrap();
        assert_eq!(log.layout, Layout::Platform);
        assert_eq!(log.signals(TorqueSource::Commanded).unwrap().tau[0][0], 5.0);
        assert_eq!(log.signals(TorqueSource::Measured).unwrap().tau[1][0], 8.0);
    }

    #[test]
    fn bad_logs_name_the_line() {
        let e = |t: &str| Log::parse(t, "x.csv").unwrap_err().to_string();
        let s = plain(12).replace("0.004,0.1", "0.004,nan");
        assert!(
            e(&s).contains("line 4") && e(&s).contains("`pos1`"),
            "{}",
            e(&s)
        );
        let s = plain(12).replace("0.006,", "0.001,");
        assert!(
            e(&s).contains("line 5") && e(&s).contains("increase"),
            "{}",
            e(&s)
        );
        let s = plain(12).replace("0.004,0.1,0.2", "0.004,0.1");
        assert!(
            e(&s).contains("line 4") && e(&s).contains("6 fields"),
            "{}",
            e(&s)
        );
        assert!(e(&plain(5)).contains("5 data rows"));
        assert!(e("time,pos1\n0,1\n").contains("lacks the columns pos2"));
        assert!(e("0,1,2\n").contains("no header"));
        assert!(e("").contains("empty"));
        assert!(e("time,time\n").contains("twice"));
    }
}
