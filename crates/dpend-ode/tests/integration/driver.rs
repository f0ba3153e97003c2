//! Output schedule, streaming, errors and edge cases of the driver.

use crate::common::*;
use dpend_ode::{integrate, solve, Dopri5, Dopri5Options, OdeError, Output, Record, Rk4, Stepper};

fn tight() -> Dopri5Options<2> {
    Dopri5Options::with_tol(1e-12, 1e-12).expect("tol")
}

#[test]
fn every_dt_samples_exact_times_from_dense_output() {
    let mut s = Dopri5::new(oscillator, 0.0, [0.0, 1.0], 10.0, tight()).expect("setup");
    let sol = solve(&mut s, &Output::Every(0.1), &[]).expect("solve");
    assert_eq!(sol.t.len(), 101);
    for (k, (t, y)) in sol.t.iter().zip(&sol.y).enumerate() {
        // k·dt exact to the decimal step: the double nearest k/10
        // (`k as f64 * 0.1` would give 0.30000000000000004 at k = 3).
        let decimal: f64 = format!("{}.{}", k / 10, k % 10).parse().expect("decimal");
        assert_eq!(*t, decimal);
        assert!(dist(y, &oscillator_exact(*t)) < 1e-10, "t = {t}");
    }
    assert_eq!(*sol.t.last().expect("last"), 10.0);
    // The samples come from the interpolant: the steps are those of a run
    // without output.
    let mut s2 = Dopri5::new(oscillator, 0.0, [0.0, 1.0], 10.0, tight()).expect("setup");
    let end = solve(&mut s2, &Output::End, &[]).expect("solve");
    assert_eq!(sol.report.stats, end.report.stats);
    assert_eq!(sol.report.y, end.report.y);
}

#[test]
fn output_at_given_times_and_end_only() {
    let times = vec![0.0, 0.5, 0.5, 2.0, 7.25];
    let mut s = Dopri5::new(oscillator, 0.0, [0.0, 1.0], 7.25, tight()).expect("setup");
    let sol = solve(&mut s, &Output::At(times.clone()), &[]).expect("solve");
    assert_eq!(sol.t, times);
    let mut s = Dopri5::new(oscillator, 0.0, [0.0, 1.0], 3.0, tight()).expect("setup");
    let sol = solve(&mut s, &Output::End, &[]).expect("solve");
    assert_eq!(sol.t, vec![3.0]);
    assert!(dist(&sol.y[0], &oscillator_exact(3.0)) < 1e-10);
}

#[test]
fn steps_output_and_streaming_use_constant_memory() {
    let mut s = Dopri5::new(oscillator, 0.0, [0.0, 1.0], 1000.0, tight()).expect("setup");
    let (mut n, mut last_t) = (0u64, f64::NEG_INFINITY);
    let rep = integrate(&mut s, &Output::Steps, &[], |r| {
        if let Record::Sample { t, .. } = r {
            assert!(*t > last_t);
            last_t = *t;
            n += 1;
        }
    })
    .expect("run");
    assert_eq!(n, rep.stats.n_accept + 1);
    assert_eq!(last_t, 1000.0);
    assert!(dist(&rep.y, &oscillator_exact(1000.0)) < 1e-8);
}

#[test]
fn backward_in_time() {
    // From (sin 5, cos 5) at t = 5 back to t = 0.
    let y5 = oscillator_exact(5.0);
    let mut s = Dopri5::new(oscillator, 5.0, y5, 0.0, tight()).expect("setup");
    let sol = solve(&mut s, &Output::Every(0.5), &[]).expect("solve");
    assert_eq!(sol.t.len(), 11);
    assert_eq!(sol.t[1], 4.5);
    for (t, y) in sol.t.iter().zip(&sol.y) {
        assert!(dist(y, &oscillator_exact(*t)) < 1e-10, "t = {t}");
    }
    let mut r = Rk4::new(oscillator, 5.0, y5, 0.0, 1e-3).expect("setup");
    let sol = solve(&mut r, &Output::End, &[]).expect("solve");
    assert!(dist(&sol.y[0], &[0.0, 1.0]) < 1e-10);
}

#[test]
fn zero_length_span_returns_y0() {
    for out in [
        Output::Steps,
        Output::Every(0.1),
        Output::End,
        Output::At(vec![1.0]),
    ] {
        let mut s = Dopri5::new(oscillator, 1.0, [0.3, 0.4], 1.0, tight()).expect("setup");
        let sol = solve(&mut s, &out, &[]).expect("solve");
        assert_eq!(sol.t, vec![1.0], "{out:?}");
        assert_eq!(sol.y, vec![[0.3, 0.4]]);
    }
}

#[test]
fn blow_up_is_reported_with_its_time() {
    // y' = y², y(0) = 1: y = 1/(1 - t) blows up at t = 1.
    let f = |_t: f64, y: &[f64; 1]| [y[0] * y[0]];
    let mut s = Dopri5::new(
        f,
        0.0,
        [1.0],
        2.0,
        Dopri5Options::with_tol(1e-8, 1e-8).expect("tol"),
    )
    .expect("setup");
    let err = solve(&mut s, &Output::End, &[]).expect_err("must fail");
    let t = match err {
        OdeError::NonFinite { t }
        | OdeError::StepSizeTooSmall { t, .. }
        | OdeError::TooManySteps { t, .. } => t,
        other => panic!("unexpected {other}"),
    };
    assert!(t > 0.99 && t <= 1.0 + 1e-6, "stopped at {t}");
    assert!(err.to_string().contains("t = "));
    // With RK4 the state overflows to infinity: NonFinite, with the time.
    let mut r = Rk4::new(f, 0.0, [1.0], 2.0, 0.01).expect("setup");
    match solve(&mut r, &Output::End, &[]) {
        Err(OdeError::NonFinite { t }) => assert!(t > 0.9 && t < 2.0, "t = {t}"),
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn too_many_steps() {
    let mut opts = tight();
    opts.max_steps = 10;
    let mut s = Dopri5::new(oscillator, 0.0, [0.0, 1.0], 100.0, opts).expect("setup");
    match solve(&mut s, &Output::End, &[]) {
        Err(OdeError::TooManySteps { t, max_steps: 10 }) => assert!(t > 0.0 && t < 100.0),
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn invalid_options_name_the_field() {
    let cases: Vec<(Result<Dopri5Options<2>, OdeError>, &str)> = vec![
        (Dopri5Options::with_tol(-1.0, 1e-6), "rtol"),
        (Dopri5Options::with_tol(f64::NAN, 1e-6), "rtol"),
        (Dopri5Options::with_tol(1e-6, -1.0), "atol"),
        (Dopri5Options::with_tol(0.0, 0.0), "rtol"),
    ];
    for (r, field) in cases {
        match r {
            Err(OdeError::InvalidOption { field: f, .. }) => assert_eq!(f, field),
            other => panic!("expected error on {field}, got {other:?}"),
        }
    }
    let bad_h = Dopri5::new(oscillator, 0.0, [0.0, 1.0], 1.0, Dopri5Options::fixed(0.0));
    assert!(matches!(
        bad_h,
        Err(OdeError::InvalidOption { field: "h", .. })
    ));
    let mut o = tight();
    o.h_max = Some(-1.0);
    assert!(matches!(
        Dopri5::new(oscillator, 0.0, [0.0, 1.0], 1.0, o),
        Err(OdeError::InvalidOption { field: "h_max", .. })
    ));
    assert!(matches!(
        Dopri5::new(oscillator, 0.0, [0.0, 1.0], f64::INFINITY, tight()),
        Err(OdeError::InvalidOption { field: "t_end", .. })
    ));
    assert!(matches!(
        Dopri5::new(oscillator, 0.0, [f64::NAN, 1.0], 1.0, tight()),
        Err(OdeError::NonFinite { t: 0.0 })
    ));
    let mut s = Dopri5::new(oscillator, 0.0, [0.0, 1.0], 1.0, tight()).expect("setup");
    assert!(matches!(
        solve(&mut s, &Output::Every(-0.1), &[]),
        Err(OdeError::InvalidOption { field: "dt", .. })
    ));
    let mut s = Dopri5::new(oscillator, 0.0, [0.0, 1.0], 1.0, tight()).expect("setup");
    assert!(matches!(
        solve(&mut s, &Output::At(vec![0.5, 0.2]), &[]),
        Err(OdeError::InvalidOption { .. })
    ));
    let mut s = Dopri5::new(oscillator, 0.0, [0.0, 1.0], 1.0, tight()).expect("setup");
    assert!(solve(&mut s, &Output::At(vec![2.0]), &[]).is_err());
}

#[test]
fn h_max_is_respected() {
    let mut o = tight();
    o.tol = dpend_ode::Tolerance::new(1e-3, 1e-3).expect("tol");
    o.h_max = Some(0.01);
    let mut s = Dopri5::new(oscillator, 0.0, [0.0, 1.0], 1.0, o).expect("setup");
    let mut prev = 0.0;
    while !s.finished() {
        s.step().expect("step");
        assert!(s.t() - prev <= 0.01 * (1.0 + 1e-12));
        prev = s.t();
    }
    assert!(s.stats().n_accept >= 100);
}

#[test]
fn per_component_tolerances() {
    let tol = dpend_ode::Tolerance::per_component([1e-12, 1e-3], [1e-12, 1e-3]).expect("tol");
    let o = Dopri5Options { tol, ..tight() };
    let mut s = Dopri5::new(oscillator, 0.0, [0.0, 1.0], 5.0, o).expect("setup");
    while !s.finished() {
        s.step().expect("step");
    }
    // The tight first component drives the step size.
    assert!(dist(s.y(), &oscillator_exact(5.0)) < 1e-9);
}

#[test]
fn consumer_can_stop_the_run() {
    use std::ops::ControlFlow;
    let mut s = Dopri5::new(oscillator, 0.0, [0.0, 1.0], 100.0, tight()).expect("setup");
    let mut n = 0;
    let rep = dpend_ode::integrate_until(&mut s, &Output::Every(0.1), &[], |_r| {
        n += 1;
        if n == 25 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .expect("run");
    assert!(rep.interrupted);
    assert_eq!(rep.stopped_by, None);
    // The 25th sample is t = 2.4; the run ends there, on the interpolant.
    assert!((rep.t - 2.4).abs() < 1e-12, "{}", rep.t);
    assert!(dist(&rep.y, &oscillator_exact(2.4)) < 1e-10);
    assert!(s.finished());
}
