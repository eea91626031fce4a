//! Closed-loop behaviour: one agent, the paper's case studies, N-agent formations, determinism,
//! decentralization and divergence.

use super::*;
use crate::control::cooperative::central_grasp_forces;
use crate::control::{
    AgentCommand, AgentController, AgentGains, NullSpaceMode, PointReference, Sensors,
};
use crate::math::{Nu, Vec2, Q};
use crate::model::{forward_dynamics, null_space_basis, pfaffian, reduced_terms, WmmParams};
use crate::plant::collective::{payload_pose, payload_twist};
use crate::plant::Rk4;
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
    let p = WmmParams::default();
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
    assert!(drift < 1e-8, "relative energy drift {drift:e}");
    assert!(constraint < 1e-14, "|A qdot| = {constraint:e}");
}

#[test]
fn energy_test_fails_with_a_broken_bias_term() {
    // The guard of the test above: 1 % off in h~ makes the same run drift by far more than 1e-8.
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
fn single_agent_converges_below_a_millimetre_after_4_s() {
    let (ee, base) = single_errors(NullSpaceMode::Prioritized);
    assert!(
        ee < 1e-3 && base < 1e-3,
        "after 4 s: ee {ee:e} m, base {base:e} m"
    );
}

#[test]
fn paper_null_space_form_couples_the_tasks() {
    // The paper's eq. (16) projected by N^T keeps the end-effector exact but leaves a base error
    // that the strictly prioritized form removes.
    let (ee_p, base_p) = single_errors(NullSpaceMode::Paper);
    let (_, base_s) = single_errors(NullSpaceMode::Prioritized);
    assert!(ee_p < 1e-3, "paper form, ee {ee_p:e}");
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
    assert!(closure < 1e-9, "closure residual {closure:e}");
    (e0, e2, payload, ee, base, int_err, o)
}

#[test]
fn paper_case1_converges() {
    let (e0, e2, payload, ee, base, int_err, _) = case_summary(&Scenario::paper_case1());
    assert!(e0 > 0.05, "there must be an initial error: {e0}");
    assert!(
        e2 < 0.05 * e0,
        "payload error at 2 s {e2:e} vs initial {e0:e}"
    );
    assert!(
        payload < 1e-3 && ee < 1e-3 && base < 1e-3,
        "after 4 s: payload {payload:e}, ee {ee:e}, base {base:e}"
    );
    assert!(
        int_err < 0.1,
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
        p2 < 0.01 && base2 < 0.01,
        "case II must stay bounded: payload {p2:e}, base {base2:e}"
    );
    assert!(i2 >= i1, "internal force error {i2} vs {i1}");
}

#[test]
fn formations_converge() {
    for n in [3, 4, 6, 8] {
        let mut s = Scenario::formation(n).unwrap();
        s.duration = 8.0;
        let (e0, e2, payload, ee, base, int_err, _) = case_summary(&s);
        assert!(
            e2 < 0.05 * e0,
            "N = {n}: payload error at 2 s {e2:e} vs {e0:e}"
        );
        assert!(
            payload < 1e-3 && ee < 1e-3 && base < 1e-3,
            "N = {n}: payload {payload:e} ee {ee:e} base {base:e}"
        );
        assert!(int_err < 0.5, "N = {n}: internal force error {int_err}");
    }
}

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
    for k in 0..1500 {
        sim.step().unwrap();
        if k % 100 != 0 {
            continue;
        }
        // the last period's commands were computed at time t - dt from the state then: recompute
        // both ways on the current state
        let t = sim.t;
        let pose = payload_pose(&sim.x);
        let twist = payload_twist(&sim.x);
        let central = central_grasp_forces(&sim.setup.plan, t, &pose, &twist).unwrap();
        for (i, agent) in sim.setup.agents.iter().enumerate() {
            let s = sim.setup.collective.sensors(&sim.x, i, Vec2::zeros());
            let (p_est, tw_est) = agent.estimate_payload(&s);
            let mut d = p_est - pose;
            d.z = crate::model::wrap_angle(d.z);
            assert!(
                d.norm() < 1e-9 && (tw_est - twist).norm() < 1e-9,
                "agent {i} estimate off by {d}"
            );
            let (cmd, _) = agent.command(&sim.setup.plan.reference.at(t), &p_est, &tw_est, t);
            assert!(
                (cmd.ee_force - central[i]).norm() < 1e-9,
                "agent {i}: {} vs {}",
                cmd.ee_force,
                central[i]
            );
        }
    }
}

#[test]
fn repeated_runs_are_bitwise_equal_and_batches_match() {
    let mut s = Scenario::paper_case1();
    s.duration = 2.0;
    let a = simulate(&s).unwrap().record;
    let b = simulate(&s).unwrap().record;
    assert_eq!(a, b);
    let mut s2 = Scenario::formation(3).unwrap();
    s2.duration = 1.0;
    let batch = simulate_many(&[s.clone(), s2.clone(), s.clone()]);
    assert_eq!(batch[0].as_ref().unwrap().record, a);
    assert_eq!(batch[2].as_ref().unwrap().record, a);
    assert_eq!(
        batch[1].as_ref().unwrap().record,
        simulate(&s2).unwrap().record
    );
}

#[test]
fn divergence_stops_with_time_quantity_and_keeps_results() {
    let mut s = Scenario::paper_case1();
    s.dt = 0.05; // far too large for the stiff impedance loop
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
    s.agents[1].base_start.y -= 3.0;
    assert!(matches!(
        s.build(),
        Err(crate::Error::Unreachable { agent: 1, .. })
    ));
    let mut s = Scenario::paper_case1();
    s.payload.mass = -2.0;
    assert!(s.build().unwrap_err().to_string().contains("payload.mass"));
    let v = crate::config::Value::table()
        .with("payload", crate::config::Value::table().with("mas", 3.0));
    let e = Scenario::from_value(&v).unwrap_err();
    assert!(e.to_string().contains("payload.mas"), "{e}");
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
