//! The closed-chain plant against Newton's laws, a dense KKT solve, and energy conservation.

use super::collective::*;
use super::*;
use crate::error::Error;
use crate::math::{perp, rotate, Nu, Vec2, Vec3};
use crate::model::{end_effector, reduced_terms, WmmParams};
use crate::payload::{grasp_map, PayloadInertia};
use crate::scenario::Scenario;
use crate::testutil::Rng;
use nalgebra::{DMatrix, DVector};

fn random_collective(rng: &mut Rng, n: usize) -> (Collective, Vec<f64>, Vec<Nu>) {
    let grasps: Vec<Vec2> = (0..n)
        .map(|i| crate::math::unit(std::f64::consts::TAU * i as f64 / n as f64) * 0.4)
        .collect();
    let c = Collective {
        agents: (0..n).map(|_| WmmParams::default()).collect(),
        payload: PayloadInertia {
            mass: rng.uniform(0.5, 5.0),
            inertia: rng.uniform(0.01, 0.5),
        },
        grasps,
        baumgarte: Baumgarte {
            alpha: 7.0,
            beta: 9.0,
        },
    };
    let mut x = vec![0.0; c.state_len()];
    for v in x.iter_mut() {
        *v = rng.uniform(-1.0, 1.0);
    }
    let tau = (0..n).map(|_| rng.nu()).collect();
    (c, x, tau)
}

#[test]
#[allow(clippy::needless_range_loop)] // agent i indexes several parallel arrays
fn newton_euler_and_action_reaction_hold_with_solved_grasp_forces() {
    let mut rng = Rng::new(21);
    for n in [2, 3, 5, 8] {
        for _ in 0..20 {
            let (c, x, tau) = random_collective(&mut rng, n);
            let mut ws = Workspace::new(n);
            let mut xd = vec![0.0; c.state_len()];
            c.forward_dynamics(&x, &tau, &mut ws, &mut xd).unwrap();
            let psi = x[2];
            // payload: M_o xdd_o = sum W_i F_i
            let acc = Vec3::new(xd[3], xd[4], xd[5]);
            let mut wrench = Vec3::zeros();
            for i in 0..n {
                wrench += grasp_map(rotate(psi, c.grasps[i])) * ws.grasp_forces[i];
            }
            let res = c.payload.mass_matrix() * acc - wrench;
            assert!(
                res.norm() < 1e-9 * (1.0 + wrench.norm()),
                "Newton-Euler residual {res}"
            );
            // each agent: M~ nudot + h~ = tau - J^T F_i (the reaction of the force it applies)
            for i in 0..n {
                let (q, nu) = (agent_q(&x, i), agent_nu(&x, i));
                let t = reduced_terms(&c.agents[i], &q, &nu);
                let o = PAYLOAD_STATE + AGENT_STATE * i + 7;
                let nudot = Nu::from_column_slice(&xd[o..o + 4]);
                let r = t.mass * nudot + t.bias - tau[i]
                    + t.ee.jacobian.transpose() * ws.grasp_forces[i];
                assert!(
                    r.norm() < 1e-9 * (1.0 + tau[i].norm()),
                    "agent {i} residual {r}"
                );
            }
        }
    }
}

/// The same accelerations and forces from one dense solve of the whole KKT system.
#[allow(clippy::needless_range_loop)] // agent i indexes several parallel arrays
fn dense_kkt(c: &Collective, x: &[f64], tau: &[Nu]) -> (DVector<f64>, Vec<Vec2>) {
    let n = c.len();
    let dim = 4 * n + 3 + 2 * n;
    let mut a = DMatrix::zeros(dim, dim);
    let mut b = DVector::zeros(dim);
    let (pose, tw) = (payload_pose(x), payload_twist(x));
    let (alpha, beta) = (c.baumgarte.alpha, c.baumgarte.beta);
    let po = 4 * n;
    a.fixed_view_mut::<3, 3>(po, po)
        .copy_from(&c.payload.mass_matrix());
    for i in 0..n {
        let (q, nu) = (agent_q(x, i), agent_nu(x, i));
        let t = reduced_terms(&c.agents[i], &q, &nu);
        let (ai, fi) = (4 * i, 4 * n + 3 + 2 * i);
        let j = t.ee.jacobian;
        let r = rotate(pose.z, c.grasps[i]);
        let w = grasp_map(r);
        // agent rows: M~ nudot + J^T F = tau - h~
        a.fixed_view_mut::<4, 4>(ai, ai).copy_from(&t.mass);
        a.fixed_view_mut::<4, 2>(ai, fi).copy_from(&j.transpose());
        b.fixed_rows_mut::<4>(ai).copy_from(&(tau[i] - t.bias));
        // payload rows: M_o xdd - sum W F = 0
        a.fixed_view_mut::<3, 2>(po, fi).copy_from(&(-w));
        // closure rows: J nudot - W^T xdd = -Jdot nu - psid^2 r - 2 alpha phid - beta^2 phi
        a.fixed_view_mut::<2, 4>(fi, ai).copy_from(&j);
        a.fixed_view_mut::<2, 3>(fi, po)
            .copy_from(&(-w.transpose()));
        let phi = t.ee.position - (Vec2::new(pose.x, pose.y) + r);
        let phid = j * nu - (Vec2::new(tw.x, tw.y) + perp(r) * tw.z);
        let rhs = -t.ee.bias - r * (tw.z * tw.z) - phid * (2.0 * alpha) - phi * (beta * beta);
        b.fixed_rows_mut::<2>(fi).copy_from(&rhs);
    }
    let sol = a.lu().solve(&b).unwrap();
    let forces = (0..n)
        .map(|i| Vec2::new(sol[4 * n + 3 + 2 * i], sol[4 * n + 4 + 2 * i]))
        .collect();
    (sol, forces)
}

#[test]
fn o_n_solve_equals_dense_kkt_solve() {
    let mut rng = Rng::new(22);
    for n in [2, 3, 4, 7] {
        for _ in 0..20 {
            let (c, x, tau) = random_collective(&mut rng, n);
            let mut ws = Workspace::new(n);
            let mut xd = vec![0.0; c.state_len()];
            c.forward_dynamics(&x, &tau, &mut ws, &mut xd).unwrap();
            let (sol, forces) = dense_kkt(&c, &x, &tau);
            for i in 0..n {
                let o = PAYLOAD_STATE + AGENT_STATE * i + 7;
                for k in 0..4 {
                    let (fast, dense) = (xd[o + k], sol[4 * i + k]);
                    assert!(
                        (fast - dense).abs() < 1e-10 * (1.0 + dense.abs()),
                        "nudot {fast} vs {dense}"
                    );
                }
                assert!((ws.grasp_forces[i] - forces[i]).norm() < 1e-10 * (1.0 + forces[i].norm()));
            }
            for k in 0..3 {
                assert!((xd[3 + k] - sol[4 * n + k]).abs() < 1e-10 * (1.0 + sol[4 * n + k].abs()));
            }
        }
    }
}

/// Case I's configuration set in motion: payload twist `tw`, each agent's `nu` the least-norm
/// solution of `J nu = grasp point velocity`, so the closure holds at position and velocity level.
fn moving_closed_chain(tw: Vec3) -> (Collective, Vec<f64>) {
    let setup = Scenario::paper_case1().build().unwrap();
    let c = setup.collective.clone();
    let mut x = setup.x0.clone();
    x[3..6].copy_from_slice(tw.as_slice());
    for i in 0..c.len() {
        let q = agent_q(&x, i);
        let j = end_effector(&c.agents[i], &q, &Nu::zeros()).jacobian;
        let r = rotate(x[2], c.grasps[i]);
        let v = Vec2::new(tw.x, tw.y) + perp(r) * tw.z;
        let jjt = (j * j.transpose()).try_inverse().unwrap();
        let nu = j.transpose() * (jjt * v);
        let o = PAYLOAD_STATE + AGENT_STATE * i + 7;
        x[o..o + 4].copy_from_slice(nu.as_slice());
    }
    (c, x)
}

fn energy_drift(c: &Collective, x0: &[f64], dt: f64, duration: f64) -> (f64, f64) {
    let n = c.len();
    let mut x = x0.to_vec();
    let tau = vec![Nu::zeros(); n];
    let mut ws = Workspace::new(n);
    let mut rk = Rk4::new(x.len());
    let e0 = c.kinetic_energy(&x);
    let mut max_res: f64 = 0.0;
    let steps = (duration / dt).round() as usize;
    for k in 0..steps {
        rk.step(&mut x, k as f64 * dt, dt, |_, s, d| {
            c.forward_dynamics(s, &tau, &mut ws, d)
        })
        .unwrap();
        for i in 0..n {
            max_res = max_res.max(c.closure(&x, i).residual.norm());
        }
    }
    (((c.kinetic_energy(&x) - e0) / e0).abs(), max_res)
}

#[test]
fn closed_chain_conserves_energy_and_closure_without_input() {
    let (c, x0) = moving_closed_chain(Vec3::new(0.15, -0.1, 0.3));
    let e0 = c.kinetic_energy(&x0);
    assert!(e0 > 0.05, "the test must move something: E0 = {e0}");
    let (drift, res) = energy_drift(&c, &x0, 1e-3, 10.0);
    assert!(drift < 1e-7, "relative energy drift {drift:e}");
    assert!(res < 1e-9, "closure residual {res:e} m");
}

#[test]
fn closure_offset_decays_monotonically() {
    // start 1 mm off the closure: Baumgarte (critically damped) must shrink it at every step
    let (c, mut x) = moving_closed_chain(Vec3::zeros());
    x[0] += 1e-3;
    let tau = vec![Nu::zeros(); c.len()];
    let mut ws = Workspace::new(c.len());
    let mut rk = Rk4::new(x.len());
    let mut prev = c.closure(&x, 0).residual.norm();
    assert!((prev - 1e-3).abs() < 1e-12);
    for k in 0..2000 {
        rk.step(&mut x, k as f64 * 1e-3, 1e-3, |_, s, d| {
            c.forward_dynamics(s, &tau, &mut ws, d)
        })
        .unwrap();
        let r = c.closure(&x, 0).residual.norm();
        assert!(
            r <= prev * (1.0 + 1e-9) || r < 1e-12,
            "step {k}: residual grew {prev:e} -> {r:e}"
        );
        prev = r;
    }
    assert!(prev < 1e-9, "after 2 s the residual is {prev:e}");
}

#[test]
fn a_batch_keeps_each_failure_with_its_collective_and_the_others_bitwise_their_own() {
    use super::{Batch, ClosedChain, Plant, PlantView};
    use crate::lanes::KernelChoice;
    // three case I collectives of different payload masses, the middle one's second arm
    // angle made non-finite: its evaluation fails, naming its agent as alone, and the other
    // two evaluate and step bitwise as their closed chains alone (agents of collectives 0 and
    // 1 share the first chunk of four lanes, 1 and 2 the second)
    let kernel = KernelChoice::Auto.resolve(6).unwrap();
    let mut chains = Vec::new();
    for mass in [2.0, 2.2, 2.4] {
        let mut s = Scenario::paper_case1();
        s.payload.mass = mass;
        let setup = s.build().unwrap();
        chains.push(ClosedChain::with_kernel(setup.collective, setup.x0, kernel).unwrap());
    }
    let mut poisoned = chains[1].clone();
    poisoned.seat_mut().0[6 + 11 + 5] = f64::NAN;
    let mut batch = Batch::new([&chains[0], &poisoned, &chains[2]], kernel).unwrap();
    let tau: Vec<_> = (0..6)
        .map(|i| crate::math::Nu::new(0.1, -0.2, 0.05 * i as f64, 0.0))
        .collect();
    let (t, dt) = (0.0, 1e-3);
    batch.begin(t, dt, &tau);
    let failure = Some(Error::NonFinite {
        quantity: "state of agent 1".into(),
    });
    assert_eq!(batch.take_failure(1), failure);
    let mut ws = Workspace::for_kernel(&poisoned.collective, kernel);
    let alone = poisoned
        .collective
        .evaluate(poisoned.state(), &tau[2..4], &mut ws, None);
    assert_eq!(alone.err(), failure, "the collective alone");
    let mut own: Vec<ClosedChain> = chains.clone();
    for r in [0, 2] {
        assert_eq!(batch.take_failure(r), None);
        own[r].begin(t, dt, &tau[2 * r..2 * r + 2]).unwrap();
        let mut seat = chains[r].clone();
        batch.write_evaluation(r, &mut seat);
        for i in 0..2 {
            assert_eq!(seat.truth(i), own[r].truth(i), "collective {r} agent {i}");
        }
        assert_eq!(
            seat.kinetic_energy().to_bits(),
            own[r].kinetic_energy().to_bits()
        );
    }
    batch.advance(t, dt, &tau);
    batch.sample_sensors(&tau);
    let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    for r in [0, 2] {
        assert_eq!(batch.take_failure(r), None);
        own[r].advance(t, dt, &tau[2 * r..2 * r + 2]).unwrap();
        own[r].sample_sensors(&tau[2 * r..2 * r + 2]).unwrap();
        let mut seat = chains[r].clone();
        batch.write_state(r, &mut seat);
        batch.write_sensed(r, &mut seat);
        assert_eq!(bits(seat.state()), bits(own[r].state()), "collective {r}");
        for i in 0..2 {
            assert_eq!(
                seat.sensors(i),
                own[r].sensors(i),
                "collective {r} agent {i}"
            );
        }
    }
}
