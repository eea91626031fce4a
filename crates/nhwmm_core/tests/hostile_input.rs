//! Hostile settings, interrupts and memory limits: each refusal names the key that is wrong,
//! stopped runs keep their records, and records are reserved within a limit before running.
//! Tests are named after what used to break.

use nhwmm_core::config::Value;
use nhwmm_core::control::damped_inverse;
use nhwmm_core::control::operational_space::MAX_CONDITION;
use nhwmm_core::math::{Mat2, Vec2};
use nhwmm_core::model::{arm_inverse_kinematics, WmmParams};
use nhwmm_core::scenario::{Scenario, MAX_FORMATION_AGENTS};
use nhwmm_core::sim::{
    self, simulate, simulate_many_until, simulate_monitored, Monitor, Progress, SingleScenario,
};
use nhwmm_core::Error;
use std::ops::ControlFlow;
use std::sync::atomic::AtomicBool;

fn scenario(v: Value) -> Result<Scenario, Error> {
    Scenario::from_value(&v)
}

fn agents(agent0: Value) -> Value {
    Value::table().with("agents", vec![agent0, Value::table()])
}

fn message(r: Result<impl std::fmt::Debug, Error>) -> String {
    r.expect_err("must be refused").to_string()
}

#[test]
fn zero_step_run_names_dt_and_duration() {
    let v = Value::table().with("dt", 1.0).with("duration", 0.4);
    let m = message(scenario(v.clone()));
    assert!(
        m.contains("`duration`") && m.contains("`dt`") && m.contains("0 steps"),
        "{m}"
    );
    let m = message(SingleScenario::from_value(&v));
    assert!(
        m.contains("`duration`") && m.contains("`dt`") && m.contains("0 steps"),
        "{m}"
    );
}

#[test]
fn elbow_other_than_plus_or_minus_one_is_refused_naming_the_key() {
    for bad in [0.0, 5.0, f64::NAN, 0.5] {
        let m = message(scenario(agents(Value::table().with("elbow", bad))));
        assert!(m.contains("agents[0].elbow"), "{m}");
        let m = message(SingleScenario::from_value(
            &Value::table().with("elbow", bad),
        ));
        assert!(m.contains("`elbow`"), "{m}");
        let p = WmmParams::default();
        let r = arm_inverse_kinematics(&p, (0.0, 0.0, 0.0), Vec2::new(0.5, 0.1), bad, 0);
        assert!(matches!(r, Err(Error::InvalidParameter { .. })), "{r:?}");
    }
}

#[test]
fn nan_initial_heading_is_named_not_reported_as_unreachable() {
    let m = message(scenario(agents(
        Value::table().with("initial_heading", f64::NAN),
    )));
    assert!(m.contains("agents[0].initial_heading"), "{m}");
    let m = message(SingleScenario::from_value(
        &Value::table().with("initial_heading", f64::NAN),
    ));
    assert!(m.contains("`initial_heading`"), "{m}");
}

#[test]
fn nan_base_velocity_names_the_field() {
    let m = message(scenario(agents(
        Value::table()
            .with("base_path", "line")
            .with("base_velocity", [f64::NAN, 0.0]),
    )));
    assert!(
        m.contains("agents[0].base_velocity") && m.contains("NaN"),
        "{m}"
    );
    let m = message(scenario(agents(
        Value::table().with("base_offset", [0.0, f64::NAN]),
    )));
    assert!(
        m.contains("agents[0].base_offset") && m.contains("NaN"),
        "{m}"
    );
}

#[test]
fn huge_payload_mass_names_payload_mass() {
    let v = Value::table().with("payload", Value::table().with("mass", 1e300));
    let m = message(scenario(v));
    assert!(m.contains("`payload.mass`"), "{m}");
    let v = Value::table().with(
        "payload",
        Value::table()
            .with("mass", 2.0)
            .with("estimated_mass", -1.0),
    );
    let m = message(scenario(v));
    assert!(m.contains("`payload.estimated_mass`"), "{m}");
}

#[test]
fn huge_base_inertia_names_the_parameter_not_the_state() {
    let a = Value::table().with("params", Value::table().with("base_inertia", 1e300));
    let m = message(scenario(agents(a)));
    assert!(m.contains("agents[0].params.base_inertia"), "{m}");
    let v = Value::table().with("params", Value::table().with("base_inertia", 1e300));
    let m = message(SingleScenario::from_value(&v));
    assert!(m.contains("params.base_inertia"), "{m}");
}

#[test]
fn divergence_messages_quote_once() {
    let inner = Error::NonFinite {
        quantity: "state of agent 0".into(),
    };
    let e = Error::Diverged {
        time: 1.0,
        step: 1000,
        quantity: inner.to_string(),
        agent: Some(0),
    };
    let m = e.to_string();
    assert!(!m.contains("``"), "{m}");
    assert!(
        m.contains("`state of agent 0`") && m.contains("t = 1.000000 s"),
        "{m}"
    );
}

#[test]
fn formation_3000_is_checked_on_the_settings_it_runs_with() {
    // the preset's 20 s at every step would be a 21.6 GB record; these settings record 2 samples
    let mut s = Scenario::formation(3000).unwrap();
    s.run.duration = 0.01;
    s.run.record_every = 100_000;
    let o = simulate(&s).unwrap();
    assert!(o.error.is_none(), "{:?}", o.error);
    assert_eq!(o.steps, 10);
    assert_eq!(o.record.len(), 2);
    // and the full-length record is refused before running, naming size and remedy
    let mut s = Scenario::formation(3000).unwrap();
    s.run.record_limit = Some(16_000_000_000);
    let m = message(simulate(&s).map(|o| o.steps));
    assert!(m.contains("record_every") && m.contains("GB"), "{m}");
}

#[test]
fn record_above_its_limit_is_refused_before_running() {
    let mut s = Scenario::paper_case1();
    let bytes = sim::record_bytes(&s);
    s.run.record_limit = Some(bytes - 1);
    match simulate(&s) {
        Err(Error::OutOfMemory {
            bytes: b, limit, ..
        }) => {
            assert_eq!((b, limit), (bytes, bytes - 1))
        }
        other => panic!("{:?}", other.map(|o| o.steps)),
    }
    s.run.record_limit = Some(bytes);
    s.run.duration = 0.05;
    assert!(simulate(&s).unwrap().error.is_none());
}

#[test]
fn simulate_many_checks_the_records_together() {
    let mut s = Scenario::paper_case1();
    s.run.duration = 1.0;
    let one = sim::record_bytes(&s);
    s.run.record_limit = Some(2 * one + one / 2); // two fit, three do not
    let stop = AtomicBool::new(false);
    let m = message(simulate_many_until(
        &[s.clone(), s.clone(), s.clone()],
        &stop,
    ));
    assert!(m.contains("3 runs together"), "{m}");
    let two = simulate_many_until(&[s.clone(), s.clone()], &stop).unwrap();
    assert!(two.iter().all(|o| o.as_ref().unwrap().error.is_none()));
}

/// Stops after a given number of steps.
struct StopAt(usize);

impl Monitor for StopAt {
    fn poll(&mut self, p: Progress) -> ControlFlow<()> {
        if p.step >= self.0 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }
}

#[test]
fn interrupted_run_keeps_the_record_it_computed() {
    let mut s = Scenario::paper_case1();
    s.run.duration = 1.0;
    s.run.record_every = 10;
    let full = simulate(&s).unwrap();
    let o = simulate_monitored(&s, &mut StopAt(305)).unwrap();
    match o.error {
        Some(Error::Interrupted { time, step }) => {
            assert_eq!(step, 305);
            assert!((time - 0.305).abs() < 1e-12, "{time}");
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(o.steps, 305);
    // samples at steps 0, 10, ..., 300: bitwise the start of the uninterrupted run
    assert_eq!(o.record.len(), 31);
    for (a, b) in o.record.signals.iter().zip(&full.record.signals) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.data[..], b.data[..a.data.len()], "{}", a.name);
    }
}

#[test]
fn interrupted_single_run_keeps_the_record_it_computed() {
    let mut s = SingleScenario::default();
    s.run.duration = 1.0;
    let full = sim::simulate_single(&s).unwrap();
    let o = sim::simulate_single_monitored(&s, &mut StopAt(42)).unwrap();
    assert!(
        matches!(o.error, Some(Error::Interrupted { step: 42, .. })),
        "{:?}",
        o.error
    );
    assert_eq!(o.record.len(), 42);
    for (a, b) in o.record.signals.iter().zip(&full.record.signals) {
        assert_eq!(a.data[..], b.data[..a.data.len()], "{}", a.name);
    }
}

#[test]
fn stop_flag_stops_every_run_of_simulate_many() {
    let mut s = Scenario::paper_case1();
    s.run.duration = 5.0;
    let stop = AtomicBool::new(true);
    let outs = simulate_many_until(&[s.clone(), s.clone(), s], &stop).unwrap();
    for o in outs {
        let o = o.unwrap();
        assert!(
            matches!(o.error, Some(Error::Interrupted { step: 1, .. })),
            "{:?}",
            o.error
        );
        assert_eq!(o.record.len(), 1);
    }
}

#[test]
fn closure_residual_beyond_its_limit_ends_the_record_at_the_last_physical_sample() {
    let mut s = Scenario::paper_case1();
    s.run.duration = 2.0;
    let free = simulate(&s).unwrap();
    let res = &free.record.get("closure_residual").unwrap().data;
    let worst = res.iter().cloned().fold(0.0, f64::max);
    assert!(worst > 0.0 && worst < 1e-12, "{worst}");
    // a limit below what the run reaches: it stops where the residual first exceeds it
    s.run.closure_limit = worst / 2.0;
    let o = simulate(&s).unwrap();
    match &o.error {
        Some(Error::Diverged {
            quantity, agent, ..
        }) => {
            assert_eq!(quantity, "closure_residual");
            assert!(agent.is_some());
        }
        other => panic!("{other:?}"),
    }
    let kept = &o.record.get("closure_residual").unwrap().data;
    assert!(kept.len() < res.len());
    assert!(
        kept.iter().all(|r| *r <= worst / 2.0),
        "a recorded sample beyond the limit"
    );
    assert_eq!(kept[..], res[..kept.len()]);
}

#[test]
fn condition_numbers_are_capped_and_finite_at_singularities() {
    let (_, c) = damped_inverse(&Mat2::zeros(), 1e-3);
    assert_eq!(c, MAX_CONDITION);
    let (inv, c) = damped_inverse(&Mat2::new(1.0, 0.0, 0.0, 0.0), 1e-3);
    assert_eq!(c, MAX_CONDITION);
    assert!(inv.iter().all(|v| v.is_finite()));
    let (_, c) = damped_inverse(&Mat2::new(1.0, 0.0, 0.0, 1e-4), 1e-3);
    assert!((c - 1e4).abs() < 1e-6, "{c}");
}

/// SOAK (about 6 s of wall time in release): one simulated hour of case I, recorded every
/// 1000 steps. The loop stays closed to 1e-12 m and the tracking errors do not drift.
#[test]
fn soak_one_hour_of_case1_stays_closed_and_does_not_drift() {
    let mut s = Scenario::paper_case1();
    s.run.duration = 3600.0;
    s.run.record_every = 1000;
    let o = simulate(&s).unwrap();
    assert!(o.error.is_none(), "{:?}", o.error);
    let r = &o.record;
    let res = &r.get("closure_residual").unwrap().data;
    let worst = res.iter().cloned().fold(0.0, f64::max);
    assert!(worst < 1e-12, "closure residual {worst:e} m");
    let (t, pose, desired) = (
        &r.get("t").unwrap().data,
        &r.get("payload_pose").unwrap().data,
        &r.get("payload_pose_desired").unwrap().data,
    );
    let err = |k: usize| {
        ((desired[3 * k] - pose[3 * k]).powi(2) + (desired[3 * k + 1] - pose[3 * k + 1]).powi(2))
            .sqrt()
    };
    let max_in = |a: f64, b: f64| {
        (0..t.len())
            .filter(|&k| t[k] >= a && t[k] < b)
            .map(err)
            .fold(0.0, f64::max)
    };
    let (early, late) = (max_in(100.0, 700.0), max_in(3000.0, 3600.0));
    eprintln!("soak: closure residual {worst:.3e} m, payload error max {early:.3e} m (100-700 s), {late:.3e} m (3000-3600 s)");
    assert!(
        late <= 1.1 * early + 1e-9,
        "payload error drifts: {early:e} -> {late:e} m"
    );
}

#[test]
fn gains_beyond_their_bound_are_refused_by_name_not_reported_as_a_divergence() {
    use nhwmm_core::control::MAX_GAIN_MAGNITUDE;
    let keys = ["ee_kp", "ee_kv", "ee_kf", "base_kp", "base_kv"];
    for key in keys {
        for bad in [1e300, MAX_GAIN_MAGNITUDE * 1.01] {
            let control = Value::table().with("control", Value::table().with(key, bad));
            let m = message(scenario(control.clone()));
            assert!(
                m.contains(&format!("`{key}`")) && m.contains("at most 1e12"),
                "{m}"
            );
            let m = message(SingleScenario::from_value(&control));
            assert!(m.contains(&format!("`{key}`")), "{m}");
        }
        // the bound itself is accepted
        let control = Value::table().with("control", Value::table().with(key, MAX_GAIN_MAGNITUDE));
        assert!(scenario(control).is_ok(), "{key} = 1e12 must be accepted");
    }
    for key in ["payload_kp", "payload_kv"] {
        let control = Value::table().with("control", Value::table().with(key, [25.0, 1e300, 25.0]));
        let m = message(scenario(control));
        assert!(
            m.contains(&format!("`{key}`")) && m.contains("got 1e300"),
            "{m}"
        );
    }
}

#[test]
fn reference_values_beyond_1e12_are_refused_by_name() {
    // used to run and diverge at t = 0 (`tau` of agent 0, `state of agent 0`)
    let cases: [(&str, Value); 4] = [
        ("omega", Value::from(1e300)),
        ("amplitude", Value::from([0.0, -1e300])),
        ("velocity", Value::from([1e13, 0.0])),
        ("phase", Value::from(2e12)),
    ];
    for (key, bad) in cases {
        let v = Value::table().with("reference", Value::table().with(key, bad));
        let m = message(scenario(v));
        assert!(
            m.contains(&format!("`reference.{key}`")) && m.contains("at most 1e12"),
            "{m}"
        );
    }
    let ok = Value::table().with("reference", Value::table().with("omega", 1e12));
    assert!(scenario(ok).is_ok());
}

#[test]
fn scenario_values_beyond_1e12_are_refused_by_name() {
    // used to run and diverge at t = 0 (`state of agent 0`, `tau` of agent 0)
    let control = |k: &str, v: Value| Value::table().with("control", Value::table().with(k, v));
    let cases = [
        ("control.squeeze", control("squeeze", Value::from(1e300))),
        (
            "control.internal_force",
            control("internal_force", Value::from(-1e300)),
        ),
        (
            "reference.heading_rate",
            Value::table().with("reference", Value::table().with("heading_rate", 1e300)),
        ),
        (
            "payload.initial_offset",
            Value::table().with(
                "payload",
                Value::table().with("initial_offset", [1e300, 0.0, 0.0]),
            ),
        ),
    ];
    for (key, v) in cases {
        let m = message(scenario(v));
        assert!(
            m.contains(&format!("`{key}`")) && m.contains("at most 1e12"),
            "{m}"
        );
    }
    let m = message(scenario(Value::table().with("record_limit", 1e300)));
    assert!(
        m.contains("`record_limit`") && m.contains("from 1 to 1.8e19") && m.contains("got 1e300"),
        "{m}"
    );
    assert!(!m.contains("at least"), "{m}");
}

#[test]
fn closure_gains_beyond_1e12_are_refused_naming_their_key() {
    // used to run and diverge at step 1
    for key in ["alpha", "beta"] {
        let v = Value::table().with("closure", Value::table().with(key, 1e300));
        let m = message(scenario(v).and_then(|s| s.build()));
        assert!(
            m.contains(&format!("`closure.{key}`")) && m.contains("at most 1e12"),
            "{m}"
        );
    }
}

/// A formation above the agent cap is refused before anything of its size is built:
/// `Scenario::formation(2^31)` once asked the allocator for 800 GB and aborted the process.
#[test]
fn a_formation_above_the_cap_is_refused_before_it_is_built() {
    for n in [MAX_FORMATION_AGENTS + 1, 1 << 31, usize::MAX] {
        match Scenario::formation(n) {
            Err(Error::Config { key, message }) => {
                assert_eq!(key, "agents");
                assert_eq!(
                    message,
                    format!("{n} agents; at most {MAX_FORMATION_AGENTS}")
                );
            }
            other => panic!("formation({n}): {other:?}"),
        }
        assert!(Scenario::preset("formation", n).is_err());
    }
    assert_eq!(
        Scenario::formation(MAX_FORMATION_AGENTS)
            .unwrap()
            .agents
            .len(),
        MAX_FORMATION_AGENTS
    );
}

/// A planned reference's bad footprint radius is named by its own key (it was reported as the
/// planner's `radius`).
#[test]
fn a_planned_path_names_its_footprint_radius() {
    for r in [-1.0, f64::NAN, f64::INFINITY] {
        let v = Value::table()
            .with("start", [0.0, 0.0])
            .with("goal", [1.0, 0.0])
            .with("footprint_radius", r);
        match nhwmm_core::scenario::plan_from_value(&v) {
            Err(Error::InvalidParameter { name, .. }) => assert_eq!(name, "footprint_radius"),
            other => panic!("footprint_radius {r}: {other:?}"),
        }
        let s = Value::table().with("reference", v.clone().with("kind", "planned"));
        match Scenario::from_value(&s) {
            Err(Error::InvalidParameter { name, .. }) => {
                assert_eq!(name, "reference.footprint_radius")
            }
            other => panic!("reference.footprint_radius {r}: {other:?}"),
        }
    }
}

fn planned(start: [f64; 2], goal: [f64; 2], obstacle: ([f64; 2], f64)) -> Value {
    planned_with_radius(start, goal, obstacle, 0.2)
}

fn planned_with_radius(
    start: [f64; 2],
    goal: [f64; 2],
    obstacle: ([f64; 2], f64),
    footprint_radius: f64,
) -> Value {
    Value::table()
        .with("start", start)
        .with("goal", goal)
        .with("footprint_radius", footprint_radius)
        .with(
            "obstacles",
            vec![Value::table()
                .with("kind", "circle")
                .with("center", obstacle.0)
                .with("radius", obstacle.1)],
        )
}

fn planned_scenario(v: &Value) -> Result<Scenario, Error> {
    let Value::Table(entries) = v else {
        unreachable!()
    };
    let obstacles = entries.iter().find(|(k, _)| k == "obstacles").unwrap();
    let mut reference = Value::table().with("kind", "planned");
    for (k, x) in entries.iter().filter(|(k, _)| k != "obstacles") {
        reference = reference.with(k, x.clone());
    }
    Scenario::from_value(
        &Value::table()
            .with("obstacles", obstacles.1.clone())
            .with("reference", reference),
    )
}

/// A planned path resampled into more than MAX_WAYPOINTS points is refused before it is built,
/// naming `spacing` (a spacing of 1e-8 m used to abort the process allocating, 1e-6 m to hang,
/// and a 1e5 m path at the default spacing took 30 s for 400,003 waypoints).
#[test]
fn a_planned_path_of_too_many_waypoints_is_refused_naming_spacing() {
    use nhwmm_core::scenario::{plan_from_value, MAX_WAYPOINTS};
    let short = planned([0.0, 0.0], [2.0, 0.0], ([1.0, 0.0], 0.3));
    for spacing in [1e-8, 1e-6, 1e-300, f64::MIN_POSITIVE] {
        let v = short.clone().with("spacing", spacing);
        match plan_from_value(&v) {
            Err(Error::Config { key, message }) => {
                assert_eq!(key, "spacing");
                assert!(
                    message.contains("raise spacing") && message.contains("shorten the path"),
                    "{message}"
                );
                assert!(message.contains(&MAX_WAYPOINTS.to_string()), "{message}");
            }
            other => panic!("spacing {spacing}: {other:?}"),
        }
        match planned_scenario(&v) {
            Err(Error::Config { key, .. }) => assert_eq!(key, "reference.spacing"),
            other => panic!("reference.spacing {spacing}: {other:?}"),
        }
    }
    // the long path at the default spacing, and what its message advises
    let long = planned([0.0, 0.0], [1e5, 0.0], ([5e4, 0.0], 30.0)).with("resolution", 50.0);
    let message = match plan_from_value(&long) {
        Err(Error::Config { key, message }) => {
            assert_eq!(key, "spacing");
            message
        }
        other => panic!("{other:?}"),
    };
    let advised: f64 = message
        .split("at least ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{message}"));
    // the advised spacing plans it within the cap
    let w = plan_from_value(&long.clone().with("spacing", advised)).unwrap();
    assert!(w.points.len() <= MAX_WAYPOINTS, "{}", w.points.len());
    // the short path at an ordinary spacing still plans
    assert!(plan_from_value(&short).is_ok());
}

/// A footprint radius above 1e12 is named by its own key (it was named `reference.radius`).
#[test]
fn a_huge_planned_footprint_radius_is_named_by_its_key() {
    let v = planned_with_radius([0.0, 0.0], [2.0, 0.0], ([1.0, 0.0], 0.3), 1e300);
    match nhwmm_core::scenario::plan_from_value(&v) {
        Err(Error::InvalidParameter { name, .. }) => assert_eq!(name, "footprint_radius"),
        other => panic!("{other:?}"),
    }
    match planned_scenario(&v) {
        Err(Error::InvalidParameter { name, .. }) => assert_eq!(name, "reference.footprint_radius"),
        other => panic!("{other:?}"),
    }
}

/// Distinct start and goal in one grid cell of a coarse resolution: planned straight if the
/// line is clear, otherwise refused naming `resolution` (both used to say that the start and the
/// goal coincide).
#[test]
fn a_start_and_goal_in_one_grid_cell_do_not_coincide() {
    use nhwmm_core::scenario::plan_from_value;
    // blocked: the obstacle sits between them
    let v = planned([0.0, 0.0], [2.0, 0.0], ([1.0, 0.0], 0.3)).with("resolution", 1e9);
    match plan_from_value(&v) {
        Err(Error::Config { key, message }) => {
            assert_eq!(key, "resolution");
            assert!(message.contains("one grid cell"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    match planned_scenario(&v) {
        Err(Error::Config { key, .. }) => assert_eq!(key, "reference.resolution"),
        other => panic!("{other:?}"),
    }
    // clear: 1 cm apart, far from the obstacle, at the default resolution of 5 cm
    let v = planned([-3.0, 0.0], [-3.01, 0.0], ([1.0, 0.0], 0.3));
    let w = plan_from_value(&v).unwrap();
    assert_eq!(w.points.len(), 2);
    assert!((w.points[1] - Vec2::new(-3.01, 0.0)).norm() < 1e-12);
    // the same point still coincides
    let v = planned([-3.0, 0.0], [-3.0, 0.0], ([1.0, 0.0], 0.3));
    assert!(message(plan_from_value(&v)).contains("coincide"));
}
