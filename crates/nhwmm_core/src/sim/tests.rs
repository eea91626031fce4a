//! Closed-loop behaviour: one agent, the paper's case studies, N-agent formations, determinism,
//! decentralization and divergence.

use super::*;
use crate::control::cooperative::central_grasp_forces;
use crate::control::side_by_side::control_group;
use crate::control::{
    AgentCommand, AgentController, AgentGains, CooperativeAgent, ForceFeedforward, NullSpaceMode,
    PointReference, Sensors,
};
use crate::lanes::isa::{Avx2, Baseline};
use crate::lanes::{Kernel, KernelChoice};
use crate::math::{Nu, Vec2, Q};
use crate::model::{forward_dynamics, null_space_basis, pfaffian, reduced_terms, WmmParams};
use crate::plant::collective::{payload_pose, payload_twist};
use crate::plant::{PlantView, Rk4};
use crate::record::Record;
use crate::scenario::Scenario;

fn dist(rec: &Record, a: &str, b: &str, k: usize, i: usize, n: usize) -> f64 {
    let (x, y) = (&rec.get(a).unwrap().data, &rec.get(b).unwrap().data);
    let o = (k * n + i) * 2;
    ((x[o] - y[o]).powi(2) + (x[o + 1] - y[o + 1]).powi(2)).sqrt()
}

fn payload_error(rec: &Record, k: usize) -> f64 {
    let (p, d) = (
        &rec.get("payload_pose").unwrap().data,
        &rec.get("payload_pose_desired").unwrap().data,
    );
    ((p[3 * k] - d[3 * k]).powi(2) + (p[3 * k + 1] - d[3 * k + 1]).powi(2)).sqrt()
}

fn index_at(rec: &Record, t: f64) -> usize {
    rec.get("t")
        .unwrap()
        .data
        .iter()
        .position(|s| *s >= t - 1e-9)
        .unwrap()
}

/// Free agent, tau = 0: relative kinetic-energy drift after `duration` with RK4 at `dt`, and the
/// largest |A(q) qdot| met. `bias_scale` != 1 breaks the Coriolis term on purpose.
fn free_agent_drift(dt: f64, duration: f64, bias_scale: f64) -> (f64, f64) {
    free_agent_drift_of(WmmParams::default(), dt, duration, bias_scale)
}

fn free_agent_drift_of(p: WmmParams, dt: f64, duration: f64, bias_scale: f64) -> (f64, f64) {
    let mut x = [0.0, 0.0, 0.3, 0.0, 0.0, 0.8, -1.2, 2.0, -1.0, 1.5, -2.0];
    let mut rk = Rk4::new(11);
    let energy = |x: &[f64]| {
        let (q, nu) = (
            Q::from_column_slice(&x[..7]),
            Nu::from_column_slice(&x[7..]),
        );
        crate::model::kinetic_energy(&p, &q, &nu)
    };
    let e0 = energy(&x);
    let mut max_constraint: f64 = 0.0;
    for k in 0..(duration / dt).round() as usize {
        rk.step(&mut x, k as f64 * dt, dt, |_, s, d| {
            let (q, nu) = (
                Q::from_column_slice(&s[..7]),
                Nu::from_column_slice(&s[7..]),
            );
            let qd = null_space_basis(&p, &q) * nu;
            let nud = if bias_scale == 1.0 {
                forward_dynamics(&p, &q, &nu, &Nu::zeros(), &Vec2::zeros()).unwrap()
            } else {
                let t = reduced_terms(&p, &q, &nu);
                t.mass.cholesky().unwrap().solve(&(-t.bias * bias_scale))
            };
            max_constraint = max_constraint.max((pfaffian(&p, &q) * qd).norm());
            d[..7].copy_from_slice(qd.as_slice());
            d[7..].copy_from_slice(nud.as_slice());
            Ok(())
        })
        .unwrap();
    }
    (((energy(&x) - e0) / e0).abs(), max_constraint)
}

#[test]
fn free_agent_conserves_energy_and_constraints() {
    let (drift, constraint) = free_agent_drift(1e-3, 10.0, 1.0);
    eprintln!("free agent: drift {drift:e}, constraint {constraint:e}");
    // measured: drift 6.1e-14 (1.9e-13 with the centre of mass behind the axle), |A qdot| 2.0e-16
    assert!(drift < 2e-12, "relative energy drift {drift:e}");
    assert!(constraint < 2e-15, "|A qdot| = {constraint:e}");
}

#[test]
fn free_agent_with_its_centre_of_mass_behind_the_axle_conserves_energy() {
    let p = WmmParams {
        cm_offset: -0.08,
        ..Default::default()
    };
    let (drift, constraint) = free_agent_drift_of(p, 1e-3, 10.0, 1.0);
    eprintln!("cm_offset < 0: drift {drift:e}, constraint {constraint:e}");
    // measured: drift 6.1e-14 (1.9e-13 with the centre of mass behind the axle), |A qdot| 2.0e-16
    assert!(drift < 2e-12, "relative energy drift {drift:e}");
    assert!(constraint < 2e-15, "|A qdot| = {constraint:e}");
}

#[test]
fn energy_test_fails_with_a_broken_bias_term() {
    // The guard of the test above: 1 % off in h~ makes the same run drift by far more than 2e-12.
    let (drift, _) = free_agent_drift(1e-3, 10.0, 0.99);
    assert!(
        drift > 1e-4,
        "a broken bias term went unnoticed: drift {drift:e}"
    );
}

#[test]
fn energy_drift_is_fourth_order_in_dt() {
    let (coarse, _) = free_agent_drift(0.02, 10.0, 1.0);
    let (fine, _) = free_agent_drift(0.01, 10.0, 1.0);
    assert!(coarse / fine > 10.0, "drift ratio {}", coarse / fine);
}

fn single_errors(mode: NullSpaceMode) -> (f64, f64) {
    let mut s = SingleScenario::default();
    s.gains.null_space = mode;
    let o = simulate_single(&s).unwrap();
    assert!(o.error.is_none());
    let r = &o.record;
    let k4 = index_at(r, 4.0);
    let mut worst = (0.0f64, 0.0f64);
    for k in k4..r.len() {
        worst.0 = worst.0.max(dist(r, "ee", "ee_desired", k, 0, 1));
        worst.1 = worst.1.max(dist(r, "base", "base_desired", k, 0, 1));
    }
    worst
}

#[test]
fn single_agent_converges_after_4_s() {
    let (ee, base) = single_errors(NullSpaceMode::Prioritized);
    eprintln!("single agent, prioritized: ee {ee:e}, base {base:e}");
    assert!(
        ee < 3e-6 && base < 3e-6,
        "after 4 s: ee {ee:e} m, base {base:e} m"
    );
}

#[test]
fn paper_null_space_form_couples_the_tasks() {
    // The paper's eq. (16) projected by N^T keeps the end-effector exact but leaves a base error
    // that the strictly prioritized form removes.
    let (ee_p, base_p) = single_errors(NullSpaceMode::Paper);
    let (ee_i, base_i) = single_errors(NullSpaceMode::PaperInertial);
    let (_, base_s) = single_errors(NullSpaceMode::Prioritized);
    eprintln!("single agent: paper ee {ee_p:e} base {base_p:e}; paper_inertial ee {ee_i:e} base {base_i:e}");
    assert!(
        ee_p < 3e-6 && ee_i < 3e-6,
        "paper forms, ee {ee_p:e}, {ee_i:e}"
    );
    assert!(
        base_i > 10.0 * base_s,
        "paper_inertial form base {base_i:e} vs prioritized {base_s:e}"
    );
    assert!(
        base_p > 100.0 * base_s,
        "paper form base {base_p:e} vs prioritized {base_s:e}"
    );
}

#[test]
fn stretched_arm_keeps_torques_finite_and_reports_the_condition() {
    let p = WmmParams::default();
    let mut c = AgentController::new(p, AgentGains::default(), 1e-3).unwrap();
    // theta_2 = 0: arm at full stretch; ask the end-effector to move further out along the arm
    let q = Q::from_column_slice(&[0.0, 0.0, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0]);
    let nu = Nu::new(0.5, -0.5, 0.2, 0.0);
    let ee = crate::model::end_effector(&p, &q, &nu).position;
    let cmd = AgentCommand {
        ee: PointReference {
            position: ee + Vec2::new(0.0, 0.05),
            ..Default::default()
        },
        ee_force: Vec2::zeros(),
        base: PointReference {
            position: Vec2::new(0.2, 0.1),
            ..Default::default()
        },
    };
    let out = c
        .control(
            &Sensors {
                q,
                nu,
                wrist_force: Vec2::zeros(),
            },
            &cmd,
        )
        .unwrap();
    assert!(
        out.tau.iter().all(|t| t.is_finite() && t.abs() < 1e4),
        "tau = {}",
        out.tau
    );
    assert!(
        out.base_condition > 1e6,
        "the singular base task must be reported: {}",
        out.base_condition
    );
    // and the EE task itself stays regular thanks to the base
    assert!(out.ee_condition.is_finite());
}

fn case_summary(s: &Scenario) -> (f64, f64, f64, f64, f64, f64, Outcome) {
    let o = simulate(s).unwrap();
    assert!(o.error.is_none(), "{:?}", o.error);
    let r = &o.record;
    let n = s.agents.len();
    let e0 = payload_error(r, 0);
    let e2 = payload_error(r, index_at(r, 2.0));
    let k4 = index_at(r, 4.0);
    let (mut ee, mut base, mut payload) = (0.0f64, 0.0f64, 0.0f64);
    let mut closure: f64 = 0.0;
    let fi = r.get("internal_force").unwrap();
    let fd = &r.get("internal_force_desired").unwrap().data;
    let m = fi.width();
    let mut int_err: f64 = 0.0;
    for k in 0..r.len() {
        for i in 0..n {
            closure = closure.max(r.get("closure_residual").unwrap().data[k * n + i]);
        }
        if k < k4 {
            continue;
        }
        payload = payload.max(payload_error(r, k));
        for i in 0..n {
            ee = ee.max(dist(r, "ee", "ee_desired", k, i, n));
            base = base.max(dist(r, "base", "base_desired", k, i, n));
        }
        for j in 0..m {
            int_err = int_err.max((fi.data[k * m + j] - fd[k * m + j]).abs());
        }
    }
    assert!(closure < 1e-12, "closure residual {closure:e}"); // measured: <= 1.8e-13
    eprintln!(
        "{}: initial {e0:e}, at 2 s {e2:e}; after 4 s: payload {payload:e}, ee {ee:e}, \
         base {base:e}, internal force {int_err:e}; closure {closure:e}",
        s.name
    );
    (e0, e2, payload, ee, base, int_err, o)
}

#[test]
fn paper_case1_converges() {
    let (e0, e2, payload, ee, base, int_err, _) = case_summary(&Scenario::paper_case1());
    assert!(e0 > 0.05, "there must be an initial error: {e0}");
    assert!(
        e2 < 5e-4 * e0,
        "payload error at 2 s {e2:e} vs initial {e0:e}"
    );
    assert!(
        payload < 5e-5 && ee < 5e-5 && base < 5e-5,
        "after 4 s: payload {payload:e}, ee {ee:e}, base {base:e}"
    );
    assert!(
        int_err < 1e-3,
        "internal force off its set point by {int_err} N after 4 s"
    );
}

#[test]
fn paper_case2_stays_bounded_and_is_worse() {
    let (_, _, p1, ee1, _, i1, _) = case_summary(&Scenario::paper_case1());
    let (_, _, p2, ee2, base2, i2, _) = case_summary(&Scenario::paper_case2());
    assert!(
        p2 > 3.0 * p1 && ee2 > 3.0 * ee1,
        "case II must be worse: payload {p2:e} vs {p1:e}"
    );
    assert!(
        p2 < 2e-3 && base2 < 2e-5,
        "case II must stay bounded: payload {p2:e}, base {base2:e}"
    );
    assert!(i2 >= i1, "internal force error {i2} vs {i1}");
}

#[test]
fn formations_converge() {
    for n in [3, 4, 6, 8] {
        let mut s = Scenario::formation(n).unwrap();
        s.run.duration = 8.0;
        let (e0, e2, payload, ee, base, int_err, _) = case_summary(&s);
        eprintln!(
            "N = {n}: e2/e0 {:e}, payload {payload:e}, ee {ee:e}, base {base:e}, internal {int_err:e}",
            e2 / e0
        );
        // measured (N = 3 ... 8): e2/e0 <= 1.4e-5; payload 1.6e-6, ee 2.9e-6, base 4.2e-6 m;
        // internal force 3.0e-4 N
        assert!(
            e2 < 1.5e-4 * e0,
            "N = {n}: payload error at 2 s {e2:e} vs {e0:e}"
        );
        assert!(
            payload < 5e-5 && ee < 5e-5 && base < 5e-5,
            "N = {n}: payload {payload:e} ee {ee:e} base {base:e}"
        );
        assert!(int_err < 3e-3, "N = {n}: internal force error {int_err}");
    }
}

#[test]
fn paper_null_space_forms_leave_a_base_error_carrying_the_payload() {
    // case I: the end-effector is decoupled either way; the base is not, in the paper's forms
    let mut errors = Vec::new();
    for mode in [
        NullSpaceMode::Prioritized,
        NullSpaceMode::PaperInertial,
        NullSpaceMode::Paper,
    ] {
        let mut s = Scenario::paper_case1();
        s.agent_gains.null_space = mode;
        let (_, _, payload, ee, base, _, _) = case_summary(&s);
        eprintln!("case I, {mode:?}: payload {payload:e}, ee {ee:e}, base {base:e}");
        assert!(
            payload < 5e-5 && ee < 5e-5,
            "{mode:?}: payload {payload:e}, ee {ee:e}"
        );
        errors.push(base);
    }
    assert!(errors[0] < 2e-5, "prioritized base error {:e}", errors[0]);
    assert!(
        errors[1] > 10.0 * errors[0] && errors[1] < 3e-3,
        "{errors:?}"
    );
    assert!(
        errors[2] > 10.0 * errors[1] && errors[2] < 0.1,
        "{errors:?}"
    );
}

/// Consistency of the decentralized computation with the central one (decentralization itself:
/// `changing_another_agent_leaves_an_agents_torques_bitwise_unchanged` and
/// `torques_are_recomputed_from_the_agents_own_recorded_signals`).
#[test]
fn decentralized_shares_equal_the_central_computation() {
    // formation(5), and formation(8) with its agents renumbered (its members then join other
    // agent indices)
    let mut shuffled = Scenario::formation(8).unwrap();
    shuffled.agents = [5, 2, 7, 0, 3, 6, 1, 4]
        .iter()
        .map(|&k| shuffled.agents[k].clone())
        .collect();
    for scenario in [Scenario::formation(5).unwrap(), shuffled] {
        check_shares_against_central(scenario);
    }
}

fn check_shares_against_central(scenario: Scenario) {
    let mut sim = Simulation::new(scenario.build().unwrap()).unwrap();
    let mut worst = (0.0f64, 0.0f64);
    for k in 0..1500 {
        sim.step().unwrap();
        if k % 100 != 0 {
            continue;
        }
        // the last period's commands were computed at time t - dt from the state then: recompute
        // both ways on the current state
        let t = sim.t;
        let pose = payload_pose(sim.plant.state());
        let twist = payload_twist(sim.plant.state());
        let central = central_grasp_forces(&sim.controllers.plan, t, &pose, &twist).unwrap();
        for (i, agent) in sim.controllers.agents.iter().enumerate() {
            let s = sim
                .plant
                .collective
                .sensors(sim.plant.state(), i, Vec2::zeros());
            let (p_est, tw_est) = agent.estimate_payload(&s);
            let mut d = p_est - pose;
            d.z = crate::model::wrap_angle(d.z);
            worst.0 = worst.0.max(d.norm()).max((tw_est - twist).norm());
            assert!(
                d.norm() < 3e-11 && (tw_est - twist).norm() < 3e-11, // measured: 2.5e-12
                "agent {i} estimate off by {d}"
            );
            // a copy: `command` advances the agent's inertia estimator (fixed here)
            let (cmd, _) =
                agent
                    .clone()
                    .command(&sim.controllers.plan.reference.at(t), &p_est, &tw_est, t);
            worst.1 = worst.1.max((cmd.ee_force - central[i]).norm());
            assert!(
                (cmd.ee_force - central[i]).norm() < 3e-10, // measured: 2.2e-11
                "agent {i}: {} vs {}",
                cmd.ee_force,
                central[i]
            );
        }
    }
    eprintln!(
        "estimate vs truth {:e}, share vs central {:e}",
        worst.0, worst.1
    );
}

#[test]
fn repeated_runs_are_bitwise_equal_and_batches_match() {
    let mut s = Scenario::paper_case1();
    s.run.duration = 2.0;
    let a = simulate(&s).unwrap().record;
    let b = simulate(&s).unwrap().record;
    assert_eq!(a, b);
    let mut s2 = Scenario::formation(3).unwrap();
    s2.run.duration = 1.0;
    // the two case I runs go side by side into the lanes (sim/batch_tests.rs); formation(3)
    // alone has no other run of its shape and runs as simulate runs it
    let batch = simulate_many(&[s.clone(), s2.clone(), s.clone()]).unwrap();
    let mut on_lanes = s.clone();
    on_lanes.run.kernel = batch[0].as_ref().unwrap().kernel.unwrap().into();
    let a_lanes = simulate(&on_lanes).unwrap().record;
    assert_eq!(batch[0].as_ref().unwrap().record, a_lanes);
    assert_eq!(batch[2].as_ref().unwrap().record, a_lanes);
    assert_eq!(
        batch[1].as_ref().unwrap().record,
        simulate(&s2).unwrap().record
    );
}

/// The bits of every recorded value, by signal.
fn record_bits(rec: &Record) -> Vec<(String, Vec<u64>)> {
    rec.signals
        .iter()
        .map(|s| (s.name.clone(), s.data.iter().map(|v| v.to_bits()).collect()))
        .collect()
}

#[test]
fn runs_split_into_run_to_calls_record_bitwise_what_one_run_records() {
    let mut case1 = Scenario::paper_case1();
    case1.run.duration = 0.5;
    let mut five = Scenario::formation(5).unwrap();
    five.run.duration = 0.3;
    five.run.record_every = 7;
    for s in [case1, five] {
        let whole = simulate(&s).unwrap();
        assert!(whole.error.is_none());
        let steps = s.steps();
        // uneven pieces, a repeated target, one past the end
        for cuts in [vec![1, 2, 2, 150, steps - 1, steps + 10], vec![steps]] {
            let mut sim = Simulation::new(s.build().unwrap()).unwrap();
            let mut rec = sim.recording().unwrap();
            for &c in &cuts {
                sim.run_to(&mut rec, c, &mut Unmonitored).unwrap();
                assert_eq!(sim.step, c.min(steps), "{cuts:?}");
                assert_eq!(sim.finished(), c >= steps);
            }
            assert_eq!(
                record_bits(rec.record()),
                record_bits(&whole.record),
                "{} split at {cuts:?}",
                s.name
            );
            // a finished run records nothing more
            sim.run_to(&mut rec, steps, &mut Unmonitored).unwrap();
            assert_eq!(rec.record().len(), whole.record.len());
        }
    }
}

#[test]
fn a_diverged_run_to_keeps_its_divergence() {
    let mut s = Scenario::paper_case1();
    s.run.dt = 0.05;
    let mut sim = Simulation::new(s.build().unwrap()).unwrap();
    let mut rec = sim.recording().unwrap();
    let e = sim
        .run_to(&mut rec, s.steps(), &mut Unmonitored)
        .unwrap_err();
    assert!(matches!(e, crate::Error::Diverged { .. }), "{e}");
    assert_eq!(sim.divergence(), Some(&e));
    let (n, step) = (rec.record().len(), sim.step);
    assert_eq!(sim.run_to(&mut rec, s.steps(), &mut Unmonitored), Err(e));
    assert_eq!((rec.record().len(), sim.step), (n, step));
    assert_eq!(rec.into_record(), simulate(&s).unwrap().record);
}

#[test]
fn divergence_stops_with_time_quantity_and_keeps_results() {
    let mut s = Scenario::paper_case1();
    s.run.dt = 0.05; // far too large for the stiff impedance loop
    let o = simulate(&s).unwrap();
    let e = o.error.expect("must diverge");
    assert!(matches!(e, crate::Error::Diverged { .. }), "{e}");
    assert!(e.to_string().contains("t = "), "{e}");
    let n = o.record.len();
    assert!(n > 0 && n < s.steps() + 1, "{n} samples kept");
    for sig in &o.record.signals {
        assert!(
            sig.data
                .iter()
                .all(|v| v.is_finite() || sig.name.ends_with("condition")),
            "{} has non-finite values",
            sig.name
        );
        assert_eq!(sig.len(), n, "{}", sig.name);
    }
}

#[test]
fn bad_scenarios_are_rejected_with_names() {
    let mut s = Scenario::paper_case1();
    s.agents.truncate(1);
    assert!(matches!(
        s.build(),
        Err(crate::Error::TooFewAgents { got: 1 })
    ));
    let mut s = Scenario::paper_case1();
    s.agents[1].grasp = s.agents[0].grasp;
    assert!(matches!(
        s.build(),
        Err(crate::Error::DegenerateGrasp { .. })
    ));
    let mut s = Scenario::paper_case1();
    if let crate::scenario::BasePathSpec::Derived { offset } = &mut s.agents[1].base_path {
        offset.y -= 3.0;
    }
    assert!(matches!(
        s.build(),
        Err(crate::Error::OutOfReach { agent: 1, time, .. }) if time == 0.0
    ));
    let mut s = Scenario::paper_case1();
    s.payload.mass = -2.0;
    assert!(s.build().unwrap_err().to_string().contains("payload.mass"));
    let v = crate::config::Value::table()
        .with("payload", crate::config::Value::table().with("mas", 3.0));
    let e = Scenario::from_value(&v).unwrap_err();
    assert!(e.to_string().contains("payload.mas"), "{e}");
    for (key, bad) in [("force_feedforward", "both"), ("null_space", "papers")] {
        let v = crate::config::Value::table()
            .with("control", crate::config::Value::table().with(key, bad));
        let e = Scenario::from_value(&v).unwrap_err().to_string();
        assert!(
            e.contains(&format!("control.{key}")) && e.contains(bad),
            "{e}"
        );
    }
    let v = crate::config::Value::table().with(
        "control",
        crate::config::Value::table()
            .with("force_feedforward", "measured")
            .with("null_space", "paper_inertial"),
    );
    let g = Scenario::from_value(&v).unwrap().agent_gains;
    assert_eq!(g.force_feedforward, ForceFeedforward::Measured);
    assert_eq!(g.null_space, NullSpaceMode::PaperInertial);
}

#[test]
fn scenario_value_round_trip() {
    for s in [
        Scenario::paper_case1(),
        Scenario::paper_case2(),
        Scenario::formation(5).unwrap(),
    ] {
        let back = Scenario::from_value(&s.to_value()).unwrap();
        assert_eq!(back, s);
    }
}

/// Case I with the force-loop options: feedforward form, `k_f`, filter time, duration.
fn force_loop_case(ff: ForceFeedforward, kf: f64, filter: f64, duration: f64) -> Scenario {
    let mut s = Scenario::paper_case1();
    s.agent_gains.force_feedforward = ff;
    s.agent_gains.ee.kf = kf;
    s.agent_gains.force_filter_time = filter;
    s.run.duration = duration;
    s
}

/// The range of the end-effector inertia along the bar, `lambda`, over a default case I run
/// (both agents, every sample).
fn lambda_range() -> (f64, f64) {
    let o = simulate(&Scenario::paper_case1()).unwrap();
    assert!(o.error.is_none());
    let lam = &o.record.get("ee_inertia_along_grasp").unwrap().data;
    let lo = lam.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = lam.iter().copied().fold(0.0, f64::max);
    (lo, hi)
}

/// Largest |F_int - F_int^d| over the samples from `from` s on.
fn internal_force_error_after(o: &Outcome, from: f64) -> f64 {
    let r = &o.record;
    let (f, d) = (
        &r.get("internal_force").unwrap().data,
        &r.get("internal_force_desired").unwrap().data,
    );
    let k0 = index_at(r, from);
    let m = r.get("internal_force").unwrap().width();
    (k0 * m..f.len())
        .map(|k| (f[k] - d[k]).abs())
        .fold(0.0, f64::max)
}

#[test]
fn force_loop_thresholds_follow_the_end_effector_inertia() {
    // one period of delay: the internal-force error is multiplied per period by -lambda k_f
    // ("desired" fed forward) or 1 - lambda k_f ("measured"); unfiltered, the first is stable
    // for k_f < 1 / lambda, the second for k_f < 2 / lambda
    let (lo, hi) = lambda_range();
    eprintln!("lambda over case I: {lo} .. {hi} kg");
    assert!(lo > 0.0 && hi < 10.0 * lo);
    for (ff, bound) in [
        (ForceFeedforward::Desired, 1.0),
        (ForceFeedforward::Measured, 2.0),
    ] {
        let bad = simulate(&force_loop_case(ff, 1.15 * bound / lo, 0.0, 1.0)).unwrap();
        match &bad.error {
            Some(crate::Error::Diverged { time, .. }) => {
                eprintln!("{ff:?} at 1.15 x {bound} / lambda_min: diverged at t = {time}")
            }
            other => panic!("{ff:?} at k_f = 1.15 x {bound} / lambda_min must diverge: {other:?}"),
        }
        let good = simulate(&force_loop_case(ff, 0.85 * bound / hi, 0.0, 5.0)).unwrap();
        assert!(good.error.is_none(), "{ff:?}: {:?}", good.error);
        let e = internal_force_error_after(&good, 4.0);
        eprintln!("{ff:?} at 0.85 x {bound} / lambda_max: internal force error after 4 s {e:e} N");
        assert!(e < 1e-3, "{ff:?}: internal force error {e:e} N after 4 s");
    }
}

#[test]
fn measured_force_feedforward_is_stable_unfiltered_at_the_default_gain() {
    let kf = AgentGains::default().ee.kf;
    let o = simulate(&force_loop_case(ForceFeedforward::Measured, kf, 0.0, 5.0)).unwrap();
    assert!(o.error.is_none(), "{:?}", o.error);
    let e = internal_force_error_after(&o, 4.0);
    let p = (index_at(&o.record, 4.0)..o.record.len())
        .map(|k| payload_error(&o.record, k))
        .fold(0.0, f64::max);
    eprintln!(
        "measured, unfiltered, k_f = {kf}: internal force {e:e} N, payload {p:e} m after 4 s"
    );
    assert!(e < 1e-3, "internal force error {e:e} N");
    assert!(p < 1e-4, "payload error {p:e} m");
}

#[test]
fn desired_force_feedforward_diverges_unfiltered_at_the_default_gain() {
    let kf = AgentGains::default().ee.kf;
    let o = simulate(&force_loop_case(ForceFeedforward::Desired, kf, 0.0, 1.0)).unwrap();
    assert!(
        matches!(o.error, Some(crate::Error::Diverged { .. })),
        "{:?}",
        o.error
    );
}

#[test]
fn internal_force_follows_non_zero_set_points_in_closed_loop() {
    // the grasp forces the plant solves follow F_int^d (a squeeze, a stretch) with either form
    for ff in [ForceFeedforward::Desired, ForceFeedforward::Measured] {
        for set_point in [-10.0, 4.0] {
            let mut s = force_loop_case(ff, 0.5, 0.01, 5.0);
            s.internal_force = vec![set_point];
            let o = simulate(&s).unwrap();
            assert!(o.error.is_none(), "{:?}", o.error);
            let e = internal_force_error_after(&o, 4.0);
            let last = o.record.len() - 1;
            let f = o.record.get("internal_force").unwrap().data[last];
            eprintln!("{ff:?}, F_int^d = {set_point}: F_int = {f}, error after 4 s {e:e}");
            assert!(e < 1e-3, "{ff:?}, {set_point} N: error {e:e} N");
        }
    }
}

#[test]
fn torques_are_recomputed_from_the_agents_own_recorded_signals() {
    // agent i's torques follow from its own recorded sensor signals alone (q, nu, raw wrist
    // force, grasp joint angle and rate) and the time, bitwise, on each kernel build: on the
    // SIMD builds the run computes the two agents side by side, the recomputation each agent
    // alone in a group of one
    let mut kernels = vec![KernelChoice::Scalar, KernelChoice::Sse2];
    if Avx2::detect().is_some() {
        kernels.push(KernelChoice::Avx2);
    }
    for kernel in kernels {
        let mut s = Scenario::paper_case1();
        s.run.duration = 1.0;
        s.run.kernel = kernel;
        let setup = s.build().unwrap();
        let agents = setup.agents.clone();
        let o = simulate(&s).unwrap();
        assert!(o.error.is_none());
        let r = &o.record;
        let n = agents.len();
        let sig = |name: &str| &r.get(name).unwrap().data;
        let (t, q, nu, wf, ga, gr, tau) = (
            sig("t"),
            sig("q"),
            sig("nu"),
            sig("wrist_force_raw"),
            sig("grasp_angle"),
            sig("grasp_rate"),
            sig("tau"),
        );
        let resolved = kernel.resolve(n).unwrap();
        let mut compared = 0;
        for (i, agent) in agents.into_iter().enumerate() {
            let mut agent = [agent];
            for (k, &tk) in t.iter().enumerate() {
                let j = k * n + i;
                let sensors = crate::plant::AgentSensors {
                    own: Sensors {
                        q: Q::from_column_slice(&q[7 * j..7 * j + 7]),
                        nu: Nu::from_column_slice(&nu[4 * j..4 * j + 4]),
                        wrist_force: Vec2::new(wf[2 * j], wf[2 * j + 1]),
                    },
                    grasp_angle: ga[j],
                    grasp_rate: gr[j],
                };
                let out = match resolved {
                    Kernel::Scalar => agent[0].control(tk, &sensors).unwrap(),
                    _ => {
                        let mut out = None;
                        let reference = |a: &CooperativeAgent| a.plan.reference.at(tk);
                        let emit = |_, o| out = Some(o);
                        match Avx2::detect().filter(|_| resolved == Kernel::LanesAvx2) {
                            Some(avx2) => {
                                control_group(avx2, &mut agent, tk, reference, &[sensors], emit)
                            }
                            None => {
                                control_group(Baseline, &mut agent, tk, reference, &[sensors], emit)
                            }
                        }
                        .unwrap();
                        out.unwrap()
                    }
                };
                assert_eq!(
                    out.control.tau.as_slice(),
                    &tau[4 * j..4 * j + 4],
                    "{kernel:?}: agent {i} at t = {tk}"
                );
                compared += 1;
            }
        }
        assert_eq!(compared, n * r.len());
        assert!(compared > 2000);
    }
}

#[test]
fn changing_another_agent_leaves_an_agents_torques_bitwise_unchanged() {
    let mut sim = Simulation::new(Scenario::formation(3).unwrap().build().unwrap()).unwrap();
    for _ in 0..300 {
        sim.step().unwrap();
    }
    let before = sim.controllers.agents.clone();
    sim.step().unwrap();
    let t = sim.t - sim.settings.dt;
    let outs: Vec<_> = sim.outputs().to_vec();
    let n = before.len();
    let mut checked = 0;
    for j in 0..n {
        // agent j with another model, other gains and another sensor reading
        let mut changed = before.clone();
        let mut model = *changed[j].low_level.model();
        model.link1_length *= 1.05;
        model.base_mass *= 0.9;
        let mut gains = *changed[j].low_level.gains();
        gains.ee.kp *= 2.0;
        gains.null_space = NullSpaceMode::Paper;
        changed[j].low_level = AgentController::new(model, gains, sim.settings.dt).unwrap();
        let mut sensors: Vec<_> = outs.iter().map(|o| o.sensors).collect();
        sensors[j].own.wrist_force += Vec2::new(3.0, -2.0);
        sensors[j].own.nu[0] += 0.1;
        sensors[j].grasp_angle += 0.05;
        // all agents' controllers again, on the run's kernel (side by side on the SIMD builds:
        // agent j shares its group with the others)
        let mut controllers = Cooperative::new(changed, sim.controllers.plan.clone());
        controllers.kernel = sim.controllers.kernel;
        let mut again = Vec::new();
        controllers.control_all(t, &sensors, &mut again).unwrap();
        for (i, out) in again.iter().enumerate() {
            if i == j {
                assert_ne!(
                    out.control.tau, outs[i].control.tau,
                    "agent {j} must change"
                );
            } else {
                assert_eq!(
                    out.control.tau, outs[i].control.tau,
                    "agent {i}, agent {j} changed"
                );
                checked += 1;
            }
        }
    }
    assert_eq!(checked, n * (n - 1));
}

#[test]
fn agents_with_mismatched_models_converge_to_a_bounded_error() {
    // every agent's model off its plant by a few per cent in link lengths and masses
    let mut s = Scenario::formation(3).unwrap();
    s.run.duration = 8.0;
    let factors = [(1.03, 0.95), (0.97, 1.05), (1.02, 1.04)];
    for (a, (fl, fm)) in s.agents.iter_mut().zip(factors) {
        a.model.link1_length *= fl;
        a.model.link2_length *= 2.0 - fl;
        a.model.link1_mass *= fm;
        a.model.link2_mass *= 2.0 - fm;
        a.model.base_mass *= fm;
    }
    // the largest error of an agent's own kinematic model: |dl_1| + |dl_2|, m
    let kinematic = s
        .agents
        .iter()
        .map(|a| {
            (a.model.link1_length - a.params.link1_length).abs()
                + (a.model.link2_length - a.params.link2_length).abs()
        })
        .fold(0.0, f64::max);
    let (e0, _, payload, ee, base, int_err, o) = case_summary(&s);
    let r = &o.record;
    let n = s.agents.len();
    let est = &r.get("payload_pose_estimate").unwrap().data;
    let mut spread: f64 = 0.0;
    for k in index_at(r, 4.0)..r.len() {
        for i in 0..n {
            for j in 0..i {
                let (a, b) = (3 * (k * n + i), 3 * (k * n + j));
                let d = ((est[a] - est[b]).powi(2) + (est[a + 1] - est[b + 1]).powi(2)).sqrt();
                spread = spread.max(d);
            }
        }
    }
    eprintln!(
        "mismatch: kinematic {kinematic:e}, initial {e0:e}, after 4 s payload {payload:e}, ee {ee:e}, base {base:e}, \
         internal force {int_err:e}, estimate spread {spread:e}"
    );
    // the payload and the estimates stay within the agents' kinematic model errors
    assert!(payload < 2.0 * kinematic, "payload error {payload:e} m");
    assert!(spread < 2.0 * kinematic, "estimates' spread {spread:e} m");
    assert!(
        spread > 0.01 * kinematic,
        "the estimates must differ: {spread:e} m"
    );
    assert!(int_err < 5.0, "internal force error {int_err} N");
}

#[test]
fn agents_side_by_side_equal_agent_by_agent_but_for_the_lanes_sine_and_cosine() {
    // formation(7) after 0.1 s: groups of 4 and 3 agents; every agent's output on the SIMD
    // builds against the scalar path from the same controller state and readings
    let mut sim = Simulation::new(Scenario::formation(7).unwrap().build().unwrap()).unwrap();
    for _ in 0..100 {
        sim.step().unwrap();
    }
    let t = sim.t;
    let mut sensors: Vec<_> = sim.outputs().iter().map(|o| o.sensors).collect();
    let mut kernels = vec![Kernel::Lanes];
    if Avx2::detect().is_some() {
        kernels.push(Kernel::LanesAvx2);
    }
    let run = |kernel: Kernel, sensors: &[crate::plant::AgentSensors], paper: Option<usize>| {
        let mut agents = sim.controllers.agents.clone();
        if let Some(j) = paper {
            let mut gains = *agents[j].low_level.gains();
            gains.null_space = NullSpaceMode::Paper;
            let model = *agents[j].low_level.model();
            agents[j].low_level = AgentController::new(model, gains, sim.settings.dt).unwrap();
        }
        let mut c = Cooperative::new(agents, sim.controllers.plan.clone());
        c.kernel = kernel;
        let mut out = Vec::new();
        c.control_all(t, sensors, &mut out).map(|()| out)
    };
    let mut worst: f64 = 0.0;
    let mut rng = crate::testutil::Rng::new(7);
    for trial in 0..60 {
        // other arm and heading angles and rates, so that the sines and cosines differ somewhere
        let mut readings = sensors.clone();
        if trial > 0 {
            for r in &mut readings {
                for j in [2, 5, 6] {
                    r.own.q[j] += rng.uniform(-0.3, 0.3);
                }
                for j in 0..4 {
                    r.own.nu[j] += rng.uniform(-0.5, 0.5);
                }
            }
        }
        let paper = (trial % 2 == 1).then_some(5);
        let scalar = run(Kernel::Scalar, &readings, paper).unwrap();
        for &kernel in &kernels {
            let lanes = run(kernel, &readings, paper).unwrap();
            assert_eq!(lanes.len(), 7);
            for (i, (a, b)) in lanes.iter().zip(&scalar).enumerate() {
                let rel = |x: &[f64], y: &[f64]| {
                    let scale = y.iter().fold(1e-300f64, |m, v| m.max(v.abs()));
                    x.iter()
                        .zip(y)
                        .map(|(p, q)| (p - q).abs())
                        .fold(0.0, f64::max)
                        / scale
                };
                let d = [
                    rel(a.control.tau.as_slice(), b.control.tau.as_slice()),
                    rel(a.payload_pose.as_slice(), b.payload_pose.as_slice()),
                    rel(a.wrench.as_slice(), b.wrench.as_slice()),
                    rel(
                        a.control.ee_acceleration.as_slice(),
                        b.control.ee_acceleration.as_slice(),
                    ),
                    rel(&[a.control.base_condition], &[b.control.base_condition]),
                ];
                for v in d {
                    worst = worst.max(v);
                }
                // measured: 9.1e-15 at most over the 60 trials
                assert!(
                    d.iter().all(|v| *v <= 1e-13),
                    "{kernel:?} paper {paper:?}: agent {i} differs by {d:?}"
                );
                assert_eq!(a.sensors, b.sensors);
            }
        }
    }
    eprintln!("largest relative difference side by side vs agent by agent: {worst:e}");

    // a non-finite arm angle in the middle of the second group: M~ is not positive definite
    // there, the same error, named for the same agent
    sensors[5].own.q[5] = f64::NAN;
    let scalar = run(Kernel::Scalar, &sensors, None).unwrap_err();
    for &kernel in &kernels {
        let lanes = run(kernel, &sensors, None).unwrap_err();
        assert_eq!(lanes.0, 5);
        assert_eq!(lanes.0, scalar.0);
        assert_eq!(lanes.1.to_string(), scalar.1.to_string());
        assert!(lanes.1.to_string().contains("agent state"), "{}", lanes.1);
    }
}

/// `shoulder` and `elbow`, read off the plant's evaluation at each period start, are
/// `model::arm_joints` of the recorded `q`: bitwise on the scalar path (the same arithmetic),
/// and on the lanes (whose sine differs from libm's in the last bits) within 1e-15 m (reaches
/// 1.1e-16 m over formation(5)).
#[test]
fn recorded_arm_joints_are_those_of_the_recorded_configuration() {
    let mut kernels = vec![KernelChoice::Scalar, KernelChoice::Sse2];
    if crate::lanes::avx2_available() {
        kernels.push(KernelChoice::Avx2);
    }
    for kernel in kernels {
        let mut s = Scenario::formation(5).unwrap();
        s.run.duration = 0.3;
        s.run.kernel = kernel;
        let o = simulate(&s).unwrap();
        assert!(o.error.is_none());
        let r = &o.record;
        let (q, sh, el) = (
            &r.get("q").unwrap().data,
            &r.get("shoulder").unwrap().data,
            &r.get("elbow").unwrap().data,
        );
        let p = &s.agents[0].params;
        let mut worst: f64 = 0.0;
        for k in 0..q.len() / 7 {
            let (a, b) = crate::model::arm_joints(p, &Q::from_column_slice(&q[7 * k..7 * k + 7]));
            let (ra, rb) = (
                Vec2::new(sh[2 * k], sh[2 * k + 1]),
                Vec2::new(el[2 * k], el[2 * k + 1]),
            );
            if kernel == KernelChoice::Scalar {
                assert_eq!((ra, rb), (a, b), "sample/agent {k}");
            }
            worst = worst.max((ra - a).amax()).max((rb - b).amax());
        }
        println!("{kernel:?}: worst {worst:.1e} m");
        assert!(worst < 1e-15, "{kernel:?}: {worst:e}");
    }
}
