//! Replays: synthetic logs made by dpend from known parameters, the real
//! recordings against the rig's own simulator, bad logs.

use crate::common::Rng;
use dpend_models::RigParams;
use dpend_ode::{Dopri5, Dopri5Options, Stepper};
use dpend_rig::{
    read_params, replay, Hold, Log, Method, ReplayOptions, RigError, RigForces, TorqueSource,
};
use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/dfki")
        .join(name)
}

/// A synthetic record of the rig `rig`: time stamps `k dt` jittered by up
/// to ±0.4 dt, sinusoidal torques sampled at the stamps and held over each
/// interval (as a replay assumes), the motion integrated by dpend's Dopri5
/// at 1e-12 from `(q, q̇) = (0.3, −0.5, 0, 0)`. Returns the plain-layout
/// CSV with noise of standard deviations `sq` (angles) and `sv`
/// (velocities) added, and the noise-free angles.
fn synthetic(
    rig: &RigParams,
    seconds: f64,
    sq: f64,
    sv: f64,
    seed: u64,
) -> (String, Vec<[f64; 2]>) {
    let mut rng = Rng::new(seed);
    let dt = 0.002;
    let n = (seconds / dt) as usize + 1;
    let t: Vec<f64> = (0..n)
        .map(|k| k as f64 * dt + rng.range(-0.4, 0.4) * dt)
        .collect();
    let tau = |t: f64| {
        [
            0.8 * (std::f64::consts::TAU * 0.7 * t).sin() + 0.3,
            0.5 * (std::f64::consts::TAU * 1.3 * t + 1.0).sin(),
        ]
    };
    let p = rig.pendulum().unwrap();
    let forces = RigForces::new(rig).unwrap();
    let mut y = p.canonical_from_velocities([0.3, -0.2, 0.0, 0.0]).unwrap();
    let mut csv = String::from("time,pos1,pos2,vel1,vel2,tau1,tau2\n");
    let mut truth = Vec::with_capacity(n);
    let opts = Dopri5Options::with_tol(1e-12, 1e-12).unwrap();
    for k in 0..n {
        let u = tau(t[k]);
        let [w1, w2] = p.velocities(&y);
        let (q, qd) = ([y[0], y[1] - y[0]], [w1, w2 - w1]);
        truth.push(q);
        csv.push_str(&format!(
            "{:?},{:?},{:?},{:?},{:?},{:?},{:?}\n",
            t[k],
            q[0] + sq * rng.normal(),
            q[1] + sq * rng.normal(),
            qd[0] + sv * rng.normal(),
            qd[1] + sv * rng.normal(),
            u[0],
            u[1]
        ));
        if k + 1 < n {
            let sys = p.with_forces(forces.holding(u));
            let mut s = Dopri5::new(sys, t[k], y, t[k + 1], opts).unwrap();
            while !s.finished() {
                s.step().unwrap();
            }
            y = *s.y();
        }
    }
    (csv, truth)
}

fn dopri5(tol: f64) -> ReplayOptions {
    ReplayOptions {
        method: Method::Dopri5 {
            rtol: tol,
            atol: tol,
        },
        ..ReplayOptions::default()
    }
}

/// RMS over the record of the simulated angles against `truth`.
fn rms_against(r: &dpend_rig::Replay, truth: &[[f64; 2]]) -> [f64; 2] {
    std::array::from_fn(|j| {
        let n = truth.len() as f64;
        ((0..truth.len())
            .map(|k| (r.sim[j][k] - truth[k][j]).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
    })
}

#[test]
fn a_noise_free_synthetic_log_replays_to_the_integration_error() {
    let rig = RigParams::dfki_c0();
    for seed in [1, 2, 3] {
        let (csv, _) = synthetic(&rig, 3.0, 0.0, 0.0, seed);
        let log = Log::parse(&csv, "synthetic.csv").unwrap();
        // RK4 on the 2 ms grid: the atan's steep part (cf 100 / inertia,
        // about 2000 /s) at h λ near RK4's limit costs some 1e-4 rad.
        let w = replay(&rig, &log, &ReplayOptions::default()).unwrap().whole;
        assert!(w.rms[0] < 1e-3 && w.rms[1] < 1e-3, "{w:?}");
        // Dopri5 stopping at every log time: the truth to its tolerance.
        let w = replay(&rig, &log, &dopri5(1e-11)).unwrap().whole;
        assert!(w.max[0] < 1e-7 && w.max[1] < 1e-7, "{w:?}");
    }
}

#[test]
fn a_noisy_synthetic_log_replays_at_the_noise_level() {
    let rig = RigParams::dfki_c0();
    // Angles to 2 mrad, velocities to 0.02 rad/s (1 sigma), and the same
    // noise ten times smaller.
    let (sq, sv) = (2e-3, 2e-2);
    for seed in [2, 3, 4] {
        let (csv, truth) = synthetic(&rig, 3.0, sq, sv, seed);
        let log = Log::parse(&csv, "noisy.csv").unwrap();
        let (csv10, truth10) = synthetic(&rig, 3.0, sq / 10.0, sv / 10.0, seed);
        let log10 = Log::parse(&csv10, "noisy10.csv").unwrap();
        for opts in [ReplayOptions::default(), dopri5(1e-10)] {
            let r = replay(&rig, &log, &opts).unwrap();
            // Against the noisy measurements: the noise itself, and the
            // noise of the start carried along (a few times the noise).
            for (j, rms) in r.whole.rms.iter().enumerate() {
                assert!(
                    (sq..4.0 * sq).contains(rms),
                    "seed {seed} joint {j}: rms {rms} for noise {sq}"
                );
            }
            if opts.method == Method::Rk4 {
                continue;
            }
            // The error is the noise's: ten times less noise, ten times
            // less error against the noise-free motion.
            let r10 = replay(&rig, &log10, &opts).unwrap();
            let (e, e10) = (rms_against(&r, &truth), rms_against(&r10, &truth10));
            for j in 0..2 {
                let ratio = e[j] / e10[j];
                assert!(
                    (8.0..12.0).contains(&ratio),
                    "seed {seed} joint {j}: {} and {} (ratio {ratio})",
                    e[j],
                    e10[j]
                );
            }
        }
    }
}

/// The reference of `tests/data/rig_simulator.py` (the rig's own simulator's
/// way: relative coordinates, RK4 on the log grid, NumPy): per recording,
/// parameter change and window, `[rows, rms q1, rms q2, max q1, max q2]`.
fn reference(name: &str, params: &str, window: &str) -> [f64; 5] {
    let text = include_str!("../data/rig_simulator.txt");
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f[0] == name && f[1] == params && f[2] == window {
            return std::array::from_fn(|i| f[3 + i].parse().unwrap());
        }
    }
    panic!("no reference for {name} {params} {window}");
}

fn ablations(rig: RigParams) -> [(&'static str, RigParams); 3] {
    [
        ("given", rig),
        ("Ir=0", RigParams { ir: 0.0, ..rig }),
        (
            "cf=0",
            RigParams {
                cf1: 0.0,
                cf2: 0.0,
                ..rig
            },
        ),
    ]
}

#[test]
fn the_real_recordings_replay_as_the_rigs_own_simulator_does() {
    let rig = read_params(&data("model_parameters.yml")).unwrap();
    assert_eq!(rig, RigParams::dfki_c0());
    for name in ["trajectory_00", "trajectory_01"] {
        let log = Log::read(&data(&format!("{name}.csv"))).unwrap();
        for (label, params) in ablations(rig) {
            let r = replay(&params, &log, &ReplayOptions::default()).unwrap();
            assert_eq!(
                r.used,
                [
                    "time",
                    "pos_meas1",
                    "pos_meas2",
                    "vel_meas1",
                    "vel_meas2",
                    "tau_meas1",
                    "tau_meas2"
                ]
            );
            // Without Coulomb friction trajectory_01's model swings over the
            // top where the rig did not: chaotic after 2 s, compared there
            // only in size.
            let chaotic = name == "trajectory_01" && label == "cf=0";
            if chaotic {
                assert!(r.whole.rms.iter().all(|&e| e > 1.0), "{:?}", r.whole);
            }
            let windows = ["0.5", "1.0", "2.0", "whole"];
            assert_eq!(r.all_windows().count(), windows.len());
            for (w, key) in r.all_windows().zip(windows) {
                if chaotic && key == "whole" {
                    continue;
                }
                let want = reference(name, label, key);
                assert!(w.covered);
                assert_eq!(w.rows as f64, want[0], "{name} {label} {key}");
                let got = [w.rms[0], w.rms[1], w.max[0], w.max[1]];
                // The two RK4s step different coordinates ((θ, p) here,
                // (q, q̇) there), so their truncation errors differ; the
                // largest difference seen is 1.7e-6 rad, most are below 1e-7.
                for i in 0..4 {
                    assert!(
                        (got[i] - want[1 + i]).abs() < 5e-6,
                        "{name} {label} {key}: {got:?} vs {want:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn the_issues_targets_on_trajectory_00() {
    let rig = read_params(&data("model_parameters.yml")).unwrap();
    let log = Log::read(&data("trajectory_00.csv")).unwrap();
    let [given, no_rotor, no_coulomb] =
        ablations(rig).map(|(_, p)| replay(&p, &log, &ReplayOptions::default()).unwrap().whole);
    // What the rig's own simulator reaches: 0.085 and 0.114 rad (the
    // issue's figures, to their three decimals).
    assert!(given.rms[0] < 0.0855, "{given:?}");
    assert!(given.rms[1] < 0.1145, "{given:?}");
    // Both terms matter: without the rotor inertia the error grows (the
    // issue: 0.21 / 0.35), without the Coulomb friction more (0.46 / 0.83).
    for j in 0..2 {
        assert!(no_rotor.rms[j] > 2.0 * given.rms[j], "{no_rotor:?}");
        assert!(no_coulomb.rms[j] > 1.5 * no_rotor.rms[j], "{no_coulomb:?}");
    }
    for (got, want) in [(no_rotor.rms, [0.21, 0.35]), (no_coulomb.rms, [0.46, 0.83])] {
        for j in 0..2 {
            assert!((got[j] - want[j]).abs() < 0.005, "{got:?} vs {want:?}");
        }
    }
    // The other integrator and hold agree: RK4's error on the log grid
    // is far below the model's.
    for opts in [
        dopri5(1e-10),
        ReplayOptions {
            hold: Hold::Linear,
            ..ReplayOptions::default()
        },
    ] {
        let w = replay(&rig, &log, &opts).unwrap().whole;
        for j in 0..2 {
            assert!((w.rms[j] - given.rms[j]).abs() < 0.003, "{opts:?}: {w:?}");
        }
    }
    // The commanded torque (which includes the rig's friction
    // compensation) drives the model worse than the measured one.
    let commanded = ReplayOptions {
        torque: TorqueSource::Commanded,
        ..ReplayOptions::default()
    };
    let w = replay(&rig, &log, &commanded).unwrap().whole;
    assert_eq!(replay(&rig, &log, &commanded).unwrap().used[5], "tau_con1");
    assert!(w.rms[0] > given.rms[0] && w.rms[1] > given.rms[1], "{w:?}");
}

fn plain_log(rows: usize, dt: f64, tau: f64) -> String {
    let mut s = String::from("time,pos1,pos2,vel1,vel2,tau1,tau2\n");
    for k in 0..rows {
        s.push_str(&format!("{},0.1,0.2,0,0,{tau},0\n", k as f64 * dt));
    }
    s
}

#[test]
fn bad_logs_are_refused_naming_the_file_and_row() {
    let rig = RigParams::dfki_c0();
    let run = |text: &str, torque: TorqueSource| -> String {
        let opts = ReplayOptions {
            torque,
            ..ReplayOptions::default()
        };
        Log::parse(text, "bad.csv")
            .and_then(|log| replay(&rig, &log, &opts))
            .unwrap_err()
            .to_string()
    };
    let m = TorqueSource::Measured;
    let good = plain_log(20, 0.002, 0.0);
    // Time going back on line 6 (the header is line 1).
    let e = run(&good.replace("\n0.01,", "\n0.001,"), m);
    assert!(
        e.contains("bad.csv") && e.contains("line 7") && e.contains("increase"),
        "{e}"
    );
    // A repeated time stamp.
    let e = run(&good.replace("\n0.004,", "\n0.002,"), m);
    assert!(e.contains("line 4") && e.contains("increase"), "{e}");
    // A NaN, an empty field.
    let e = run(&good.replace("\n0.006,0.1", "\n0.006,nan"), m);
    assert!(
        e.contains("line 5") && e.contains("`pos1`") && e.contains("finite"),
        "{e}"
    );
    let e = run(&good.replace("\n0.006,0.1,0.2", "\n0.006,0.1,"), m);
    assert!(e.contains("line 5") && e.contains("`pos2`"), "{e}");
    // Missing columns.
    let e = run(&good.replace("vel2,", "v2,"), m);
    assert!(
        e.contains("bad.csv") && e.contains("lacks the column vel2"),
        "{e}"
    );
    // Too few rows.
    let e = run(&plain_log(4, 0.002, 0.0), m);
    assert!(e.contains("bad.csv") && e.contains("4 data rows"), "{e}");
    // The commanded torque of a plain log (which has one torque per joint).
    let e = run(&good, TorqueSource::Commanded);
    assert!(e.contains("bad.csv") && e.contains("plain layout"), "{e}");
    // The commanded torque of a platform log without it.
    let platform = "time,pos_meas1,pos_meas2,vel_meas1,vel_meas2,tau_meas1,tau_meas2\n".to_string()
        + &(0..12)
            .map(|k| format!("{},0,0,0,0,0,0\n", k as f64 * 0.002))
            .collect::<String>();
    let e = run(&platform, TorqueSource::Commanded);
    assert!(e.contains("bad.csv") && e.contains("`tau_con1`"), "{e}");
    assert!(Log::parse(&platform, "ok.csv")
        .and_then(|l| replay(&rig, &l, &ReplayOptions::default()))
        .is_ok());
}

#[test]
fn a_blow_up_is_an_error_naming_the_time() {
    // No torque limit and an absurd torque: the state overflows.
    let rig = RigParams {
        tl1: f64::INFINITY,
        ..RigParams::dfki_c0()
    };
    let log = Log::parse(&plain_log(20, 0.002, 1e200), "huge.csv").unwrap();
    for opts in [ReplayOptions::default(), dopri5(1e-6)] {
        let e = replay(&rig, &log, &opts).unwrap_err();
        let RigError::Replay { t: Some(t), .. } = &e else {
            panic!("{e:?}")
        };
        let msg = e.to_string();
        assert!(
            msg.contains("huge.csv") && msg.contains(&format!("t = {t}")),
            "{msg}"
        );
        // RK4 overflows; Dopri5's step control gives up first.
        if opts.method == Method::Rk4 {
            assert!(msg.contains("non-finite (the model blew up)"), "{msg}");
        }
    }
    // Within the rig's limit the same torque is clipped to 10 N m and runs.
    let r = replay(&RigParams::dfki_c0(), &log, &ReplayOptions::default()).unwrap();
    assert_eq!(r.clipped, [20, 0]);
    assert_eq!(r.tau[0][3], 10.0);
}

#[test]
fn windows_longer_than_the_record_are_reported_as_such() {
    let rig = RigParams::dfki_c0();
    // 0.8 s: the 0.5 s window is covered, 1 s and 2 s are not.
    let log = Log::parse(&plain_log(401, 0.002, 0.0), "short.csv").unwrap();
    let r = replay(&rig, &log, &ReplayOptions::default()).unwrap();
    let covered: Vec<bool> = r.all_windows().map(|w| w.covered).collect();
    assert_eq!(covered, [true, false, false, true]);
    assert_eq!(r.windows[0].rows, 251);
    assert_eq!(r.whole.rows, 401);
    let table = r.table();
    assert!(table.contains("longer than the record (0.8 s)"), "{table}");
    assert!(table.contains("whole (0.8 s)"), "{table}");
    // Released from rest at q = (0.1, 0.2): it swings, and the "measured"
    // angles stay put, so the errors are real.
    assert!(r.whole.max[0] > 0.05);
}

#[test]
fn a_linear_hold_follows_a_smooth_torque_better_than_a_zero_order_hold() {
    // A log whose torque is sampled from a smooth signal, the truth made
    // with that signal itself (Dopri5 at 1e-12): the linear hold's error is
    // second order in the spacing, the zero-order hold's first.
    let rig = RigParams::dfki_c0();
    let p = rig.pendulum().unwrap();
    let dt = 0.01;
    let tau = |t: f64| [1.5 * (3.0 * t).sin(), 0.8 * (5.0 * t).cos()];
    let smooth = move |t: f64, y: &[f64; 4], w: [f64; 2]| {
        let f = RigForces::new(&RigParams::dfki_c0())
            .unwrap()
            .holding(tau(t));
        dpend_models::GeneralizedForces::forces(&f, t, y, w)
    };
    let y0 = p.canonical_from_velocities([0.2, 0.1, 0.0, 0.0]).unwrap();
    let mut s = Dopri5::new(
        p.with_forces(smooth),
        0.0,
        y0,
        2.0,
        Dopri5Options::with_tol(1e-12, 1e-12).unwrap(),
    )
    .unwrap();
    let mut csv = String::from("time,pos1,pos2,vel1,vel2,tau1,tau2\n");
    for k in 0..=200 {
        let t = k as f64 * dt;
        while s.t() < t {
            s.step().unwrap();
        }
        let y = s.dense(t);
        let [w1, w2] = p.velocities(&y);
        let u = tau(t);
        csv.push_str(&format!(
            "{t:?},{:?},{:?},{:?},{:?},{:?},{:?}\n",
            y[0],
            y[1] - y[0],
            w1,
            w2 - w1,
            u[0],
            u[1]
        ));
    }
    let log = Log::parse(&csv, "smooth.csv").unwrap();
    let err = |hold| {
        let opts = ReplayOptions {
            hold,
            ..dopri5(1e-11)
        };
        replay(&rig, &log, &opts).unwrap().whole.max
    };
    let (zoh, lin) = (err(Hold::Zoh), err(Hold::Linear));
    for j in 0..2 {
        assert!(lin[j] < 0.05 * zoh[j], "zoh {zoh:?}, linear {lin:?}");
    }
}
