//! A closed-loop run read back from the file `dpend control simulate`
//! writes (CSV or JSON, `control::COLUMNS`), for `dpend plot control` and
//! `dpend animate --control`.
//!
//! Columns are found by name, so files written before a column existed
//! still read: without `tau1_limit`/`tau2_limit` (CSV) or `input` and
//! `torque_limit` (JSON) a joint counts as driven where any of its torques
//! is non-zero, and no limit is known; without `lqr` (CSV) or `mode` (JSON)
//! the LQR is never in charge. Every problem is a usage error naming the
//! file, the line or key, and the column.

use crate::error::UsageError;
use std::path::Path;

/// The largest run file read, bytes (a run holds at most 2·10⁶ samples).
pub const MAX_BYTES: u64 = 1 << 30;

/// A closed-loop run, as `dpend control simulate` wrote it.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// Sample times, s, strictly increasing.
    pub t: Vec<f64>,
    /// The true state (q1, q2, q̇1, q̇2), rad and rad/s (q2 relative to link 1).
    pub x: Vec<[f64; 4]>,
    /// The controller's commands, N m.
    pub commanded: Vec<[f64; 2]>,
    /// The torques acting on the joints, N m.
    pub applied: Vec<[f64; 2]>,
    /// The total energy, J, where the file has it.
    pub energy: Option<Vec<f64>>,
    /// Whether the LQR is in charge at each sample.
    pub lqr: Vec<bool>,
    /// Which joints are driven.
    pub actuated: [bool; 2],
    /// The torque limits of the driven joints, N m (infinite: none, or not known).
    pub limit: [f64; 2],
    /// The controller's name, where the file has it (JSON).
    pub controller: Option<String>,
}

fn bad<T>(msg: String) -> Result<T, UsageError> {
    Err(UsageError(msg))
}

/// The required numeric columns, in the order of [`Run`]'s fields.
const REQUIRED: [&str; 9] = [
    "t", "q1", "q2", "q1_dot", "q2_dot", "tau1_cmd", "tau2_cmd", "tau1", "tau2",
];

/// Read the run in `path` (`.csv` or `.json`); `flag` names it in errors.
///
/// # Errors
/// A usage error for a missing or unreadable file, another extension, an
/// empty file, a missing column, a value that is not a number, times that do
/// not increase, or fewer than two samples.
pub fn read(path: &Path, flag: &str) -> Result<Run, UsageError> {
    let shown = path.display();
    let json = match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("csv") => false,
        Some("json") => true,
        _ => {
            return bad(format!(
                "{flag} {shown}: give the .csv or .json file `dpend control simulate -o` wrote"
            ))
        }
    };
    let text = crate::scenario::read_limited(path, MAX_BYTES, "closed-loop run")
        .map_err(|e| UsageError(format!("{flag}: {e}")))?;
    if text.trim().is_empty() {
        return bad(format!(
            "{flag} {shown}: the file is empty (expected the {} of `dpend control simulate`)",
            if json { "JSON" } else { "CSV" }
        ));
    }
    let run = if json {
        from_json(&text).map_err(|e| UsageError(format!("{flag} {shown}: {e}")))?
    } else {
        from_csv(&text).map_err(|e| UsageError(format!("{flag} {shown}: {e}")))?
    };
    check(&run).map_err(|e| UsageError(format!("{flag} {shown}: {e}")))?;
    Ok(run)
}

fn check(run: &Run) -> Result<(), String> {
    if run.t.len() < 2 {
        return Err(format!(
            "{} sample(s); a closed-loop run needs at least two",
            run.t.len()
        ));
    }
    for k in 1..run.t.len() {
        if run.t[k] <= run.t[k - 1] {
            return Err(format!(
                "column `t`: the times must increase (sample {}: {} after {})",
                k + 1,
                run.t[k],
                run.t[k - 1]
            ));
        }
    }
    fn finite(name: &str, mut v: impl Iterator<Item = f64>) -> Result<(), String> {
        match v.position(|x| !x.is_finite()) {
            Some(k) => Err(format!(
                "column `{name}`: sample {} is not a finite number",
                k + 1
            )),
            None => Ok(()),
        }
    }
    finite("t", run.t.iter().copied())?;
    for (j, name) in ["q1", "q2", "q1_dot", "q2_dot"].iter().enumerate() {
        finite(name, run.x.iter().map(|x| x[j]))?;
    }
    for j in 0..2 {
        finite(
            &format!("tau{}_cmd", j + 1),
            run.commanded.iter().map(|u| u[j]),
        )?;
        finite(&format!("tau{}", j + 1), run.applied.iter().map(|u| u[j]))?;
    }
    Ok(())
}

/// Driven where any torque of the joint is non-zero (files without limits).
fn guess_actuated(commanded: &[[f64; 2]], applied: &[[f64; 2]]) -> [bool; 2] {
    [0, 1].map(|j| commanded.iter().chain(applied).any(|u| u[j] != 0.0))
}

fn parse_value(s: &str) -> Option<f64> {
    // Rust writes infinity as `inf`; NumPy and pandas as `inf` or `Infinity`.
    match s.trim() {
        "inf" | "Infinity" | "+inf" => Some(f64::INFINITY),
        v => v.parse().ok(),
    }
}

fn from_csv(text: &str) -> Result<Run, String> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err("the file is empty".into());
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let col = |name: &str| names.iter().position(|n| *n == name);
    let mut idx = [0usize; 9];
    for (i, name) in REQUIRED.iter().enumerate() {
        idx[i] = col(name).ok_or_else(|| {
            format!(
                "no column `{name}` in the header (a closed-loop run has {}; the header is `{}`)",
                REQUIRED.join(", "),
                header.trim()
            )
        })?;
    }
    let lqr_col = col("lqr");
    let limit_cols = match (col("tau1_limit"), col("tau2_limit")) {
        (Some(a), Some(b)) => Some([a, b]),
        _ => None,
    };
    let energy_col = col("energy");
    let mut run = Run {
        t: Vec::new(),
        x: Vec::new(),
        commanded: Vec::new(),
        applied: Vec::new(),
        energy: energy_col.map(|_| Vec::new()),
        lqr: Vec::new(),
        actuated: [false; 2],
        limit: [f64::INFINITY; 2],
        controller: None,
    };
    let mut limits: Option<[f64; 2]> = None;
    for (i, line) in lines {
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != names.len() {
            return Err(format!(
                "line {}: {} fields, the header has {}",
                i + 1,
                fields.len(),
                names.len()
            ));
        }
        let num = |c: usize| -> Result<f64, String> {
            parse_value(fields[c]).ok_or_else(|| {
                format!(
                    "line {}, column `{}`: `{}` is not a number",
                    i + 1,
                    names[c],
                    fields[c].trim()
                )
            })
        };
        let v: Vec<f64> = idx.iter().map(|&c| num(c)).collect::<Result<_, _>>()?;
        run.t.push(v[0]);
        run.x.push([v[1], v[2], v[3], v[4]]);
        run.commanded.push([v[5], v[6]]);
        run.applied.push([v[7], v[8]]);
        if let (Some(c), Some(e)) = (energy_col, run.energy.as_mut()) {
            e.push(num(c)?);
        }
        if let Some(c) = lqr_col {
            let b = num(c)?;
            if b != 0.0 && b != 1.0 {
                return Err(format!(
                    "line {}, column `lqr`: `{}` (must be 0 or 1)",
                    i + 1,
                    fields[c].trim()
                ));
            }
            run.lqr.push(b == 1.0);
        } else {
            run.lqr.push(false);
        }
        if let Some([a, b]) = limit_cols {
            let l = [num(a)?, num(b)?];
            for (j, v) in l.iter().enumerate() {
                if v.is_nan() || *v < 0.0 {
                    return Err(format!(
                        "line {}, column `tau{}_limit`: {v} (must be >= 0, or inf)",
                        i + 1,
                        j + 1
                    ));
                }
            }
            limits.get_or_insert(l);
        }
    }
    match limits {
        Some(l) => {
            run.actuated = [l[0] > 0.0, l[1] > 0.0];
            run.limit = [0, 1].map(|j| if l[j] > 0.0 { l[j] } else { f64::INFINITY });
        }
        None => run.actuated = guess_actuated(&run.commanded, &run.applied),
    }
    Ok(run)
}

fn from_json(text: &str) -> Result<Run, String> {
    use serde_json::Value;
    let doc: Value = serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
    let Some(obj) = doc.as_object() else {
        return Err("expected a JSON object (the run of `dpend control simulate`)".into());
    };
    let column = |name: &str| -> Result<Vec<f64>, String> {
        let v = obj.get(name).ok_or_else(|| {
            format!(
                "no key `{name}` (a closed-loop run has {})",
                REQUIRED.join(", ")
            )
        })?;
        let a = v
            .as_array()
            .ok_or_else(|| format!("key `{name}`: expected an array of numbers"))?;
        a.iter()
            .enumerate()
            .map(|(k, x)| {
                x.as_f64()
                    .ok_or_else(|| format!("key `{name}`, sample {}: `{x}` is not a number", k + 1))
            })
            .collect()
    };
    let cols: Vec<Vec<f64>> = REQUIRED
        .iter()
        .map(|n| column(n))
        .collect::<Result<_, _>>()?;
    let n = cols[0].len();
    for (name, c) in REQUIRED.iter().zip(&cols) {
        if c.len() != n {
            return Err(format!("key `{name}` has {} samples, `t` has {n}", c.len()));
        }
    }
    let energy = match obj.get("energy") {
        Some(_) => {
            let e = column("energy")?;
            if e.len() != n {
                return Err(format!("key `energy` has {} samples, `t` has {n}", e.len()));
            }
            Some(e)
        }
        None => None,
    };
    let lqr = match obj.get("mode") {
        Some(Value::Array(a)) => {
            if a.len() != n {
                return Err(format!("key `mode` has {} samples, `t` has {n}", a.len()));
            }
            a.iter()
                .enumerate()
                .map(|(k, m)| {
                    m.as_str().map(|s| s == "lqr").ok_or_else(|| {
                        format!("key `mode`, sample {}: `{m}` is not a string", k + 1)
                    })
                })
                .collect::<Result<_, _>>()?
        }
        Some(_) => return Err("key `mode`: expected an array of strings".into()),
        None => vec![false; n],
    };
    let commanded: Vec<[f64; 2]> = (0..n).map(|k| [cols[5][k], cols[6][k]]).collect();
    let applied: Vec<[f64; 2]> = (0..n).map(|k| [cols[7][k], cols[8][k]]).collect();
    let actuated = match obj.get("input") {
        Some(Value::Array(a)) => {
            let mut d = [false; 2];
            for v in a {
                match v.as_str() {
                    Some("tau1") => d[0] = true,
                    Some("tau2") => d[1] = true,
                    _ => {
                        return Err(format!(
                            "key `input`: `{v}` (expected \"tau1\" or \"tau2\")"
                        ))
                    }
                }
            }
            d
        }
        Some(_) => return Err("key `input`: expected an array of joint names".into()),
        None => guess_actuated(&commanded, &applied),
    };
    let limit = match obj.get("torque_limit") {
        None | Some(Value::Null) => [f64::INFINITY; 2],
        Some(Value::Array(a)) if a.len() == 2 => {
            let mut l = [f64::INFINITY; 2];
            for (j, v) in a.iter().enumerate() {
                l[j] = match v {
                    Value::Null => f64::INFINITY,
                    v => match v.as_f64() {
                        Some(x) if x > 0.0 => x,
                        _ => {
                            return Err(format!(
                                "key `torque_limit`: `{v}` (must be a number > 0 or null)"
                            ))
                        }
                    },
                };
            }
            l
        }
        Some(v) => {
            return Err(format!(
                "key `torque_limit`: `{v}` (expected [T1, T2] or null)"
            ))
        }
    };
    Ok(Run {
        t: cols[0].clone(),
        x: (0..n)
            .map(|k| [cols[1][k], cols[2][k], cols[3][k], cols[4][k]])
            .collect(),
        commanded,
        applied,
        energy,
        lqr,
        actuated,
        limit,
        controller: obj
            .get("controller")
            .and_then(Value::as_str)
            .map(str::to_string),
    })
}

impl Run {
    /// The joints' names, as `control simulate` titles them.
    pub fn inputs(&self) -> String {
        let names: Vec<&str> = [("shoulder", self.actuated[0]), ("elbow", self.actuated[1])]
            .iter()
            .filter(|(_, a)| *a)
            .map(|(n, _)| *n)
            .collect();
        if names.is_empty() {
            "no joint driven".into()
        } else {
            names.join(" and ")
        }
    }

    /// The index of the last sample at or before `t` (the first for earlier `t`).
    pub fn at_or_before(&self, t: f64) -> usize {
        self.t.partition_point(|&s| s <= t).saturating_sub(1)
    }
}
