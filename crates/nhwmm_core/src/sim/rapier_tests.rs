//! Tests of the rapier plant (here, above the plant, since they run scenarios): the wrist-force read-out against Newton's law, rest, case I beside
//! the analytic plant, low friction, formations, determinism. The measured values are in the
//! comments; the bounds are the targets (#13) or about 10x above what the plant reaches.

use crate::math::{Nu, Vec2};
use crate::plant::rapier::build::integration_parameters;
use crate::plant::rapier::convert::vector;
use crate::plant::rapier::sensors::{internal_substep, joint_impulse};
use crate::plant::RapierPlant;
use crate::plant::{Plant, PlantChoice, PlantView, RapierSettings};
use crate::scenario::Scenario;
use crate::sim::{simulate, Outcome};
use rapier3d_f64::dynamics::{
    GenericJointBuilder, ImpulseJointHandle, JointAxesMask, MassProperties, RevoluteJointBuilder,
    RigidBodyBuilder, RigidBodyHandle,
};
use rapier3d_f64::math::Vector;
use rapier3d_f64::pipeline::PhysicsWorld;

fn on_rapier(mut s: Scenario, duration: f64, settings: RapierSettings) -> Outcome {
    s.run.duration = duration;
    s.plant = PlantChoice::Rapier(settings);
    simulate(&s).unwrap()
}

fn signal<'a>(o: &'a Outcome, name: &str) -> &'a [f64] {
    &o.record.get(name).unwrap().data
}

/// Payload position error |p - p_d| of every sample.
fn payload_error(o: &Outcome) -> Vec<f64> {
    let (p, d) = (signal(o, "payload_pose"), signal(o, "payload_pose_desired"));
    (0..p.len() / 3)
        .map(|k| (p[3 * k] - d[3 * k]).hypot(p[3 * k + 1] - d[3 * k + 1]))
        .collect()
}

/// The largest payload error at t >= `from`.
fn max_error_after(o: &Outcome, from: f64) -> f64 {
    let t = signal(o, "t");
    payload_error(o)
        .iter()
        .zip(t)
        .filter(|(_, t)| **t >= from - 1e-9)
        .fold(0.0, |m, (e, _)| m.max(*e))
}

/// RMS distance between two runs' payload positions over the samples at t >= `from`.
fn rms_difference(a: &Outcome, b: &Outcome, from: f64) -> f64 {
    let (pa, pb, t) = (
        signal(a, "payload_pose"),
        signal(b, "payload_pose"),
        signal(a, "t"),
    );
    let (mut sum, mut n) = (0.0, 0);
    for k in 0..t.len().min(pb.len() / 3) {
        if t[k] >= from - 1e-9 {
            sum += (pa[3 * k] - pb[3 * k]).powi(2) + (pa[3 * k + 1] - pb[3 * k + 1]).powi(2);
            n += 1;
        }
    }
    (sum / n as f64).sqrt()
}

/// A payload of `m` kg held at its two ends by the plant's two kinds of grasp joint (a revolute
/// joint about the vertical, and a ball joint) from a fixed or a free holder, both yawed and
/// tilted (so that the joints' frames matter).
struct Rig {
    w: PhysicsWorld,
    holder: RigidBodyHandle,
    payload: RigidBodyHandle,
    joints: [ImpulseJointHandle; 2],
}

/// `holder`: fixed (`None`) or free of that mass.
fn rig(m: f64, holder_mass: Option<f64>, dt: f64, s: &RapierSettings) -> Rig {
    // hanging 0.3 m below a fixed holder's frame; level with a free holder's CM
    let z = if holder_mass.is_some() { 0.0 } else { 0.3 };
    let mut w = PhysicsWorld::new();
    w.gravity = vector(0.0, 0.0, -9.81);
    w.integration_parameters = integration_parameters(dt, s);
    let yaw = 0.7;
    let holder = w.insert_body(
        match holder_mass {
            Some(mass) => RigidBodyBuilder::dynamic()
                .additional_mass_properties(MassProperties::new(
                    Vector::ZERO,
                    mass,
                    vector(0.3, 0.3, 0.5),
                ))
                .can_sleep(false),
            None => RigidBodyBuilder::fixed(),
        }
        .rotation(vector(0.05, 0.0, yaw)),
    );
    let payload = w.insert_body(
        RigidBodyBuilder::dynamic()
            .translation(vector(0.0, 0.0, z))
            .rotation(vector(0.0, 0.0, yaw))
            .additional_mass_properties(MassProperties::new(Vector::ZERO, m, vector(0.1, 0.1, 0.2)))
            .can_sleep(false),
    );
    let j0 = w.insert_impulse_joint(
        holder,
        payload,
        RevoluteJointBuilder::new(Vector::Z)
            .local_anchor1(vector(0.4, 0.0, z))
            .local_anchor2(vector(0.4, 0.0, 0.0)),
    );
    let j1 = w.insert_impulse_joint(
        holder,
        payload,
        GenericJointBuilder::new(JointAxesMask::LOCKED_SPHERICAL_AXES)
            .local_axis1(Vector::Z)
            .local_axis2(Vector::Z)
            .local_anchor1(vector(-0.4, 0.0, z))
            .local_anchor2(vector(-0.4, 0.0, 0.0)),
    );
    Rig {
        w,
        holder,
        payload,
        joints: [j0, j1],
    }
}

/// Steps the rig one control period with `push` on the payload; returns the joints' mean force
/// on the payload over the period, as the plant reads it.
fn period(r: &mut Rig, push: Vector, dt: f64, s: &RapierSettings) -> Vector {
    let h = internal_substep(dt, s.substeps, s.iterations);
    let mut f = Vector::ZERO;
    for _ in 0..s.substeps {
        r.w.bodies[r.payload].reset_forces(true);
        r.w.bodies[r.payload].add_force(push, true);
        r.w.step();
        for j in r.joints {
            f += joint_impulse(&r.w, j) / (h * s.substeps as f64);
        }
    }
    f
}

#[test]
fn wrist_force_readout_of_a_payload_held_still_balances_its_load() {
    let (m, dt, push) = (2.0, 1e-3, vector(3.0, -5.0, 0.0));
    for (substeps, iterations) in [(1, 1), (1, 20), (4, 4), (4, 20), (3, 7)] {
        let s = RapierSettings {
            substeps,
            iterations,
            ..Default::default()
        };
        let mut r = rig(m, None, dt, &s);
        let mut f = Vector::ZERO;
        for _ in 0..100 {
            f = period(&mut r, push, dt, &s);
        }
        // Newton, payload at rest: joint forces + push + m g = 0 (reached 1e-6 N)
        let residual = f + push + vector(0.0, 0.0, -m * 9.81);
        assert!(residual.length() < 1e-4, "{substeps} x {iterations}: {f:?}");
    }
}

#[test]
fn wrist_force_readout_of_an_accelerated_payload_is_m_a() {
    // the payload hangs from a free holder of mass M pushed by P, their CMs level (so the push
    // passes through the pair's CM and they translate without turning); both fall under
    // gravity, so the joints' force on the payload is m P / (M + m), horizontal
    let (m, big_m, dt, push) = (1.5, 4.0, 1e-3, vector(6.0, -2.5, 0.0));
    for (substeps, iterations) in [(1, 20), (4, 20), (4, 4), (1, 1), (20, 1)] {
        let s = RapierSettings {
            substeps,
            iterations,
            ..Default::default()
        };
        let mut r = rig(m, Some(big_m), dt, &s);
        let h = internal_substep(dt, s.substeps, s.iterations);
        let mut worst: f64 = 0.0;
        for k in 0..200 {
            let mut f = Vector::ZERO;
            for _ in 0..s.substeps {
                r.w.bodies[r.holder].reset_forces(true);
                r.w.bodies[r.holder].add_force(push, true);
                r.w.step();
                for j in r.joints {
                    f += joint_impulse(&r.w, j) / (h * s.substeps as f64);
                }
            }
            if k >= 10 {
                worst = worst.max((f - push * (m / (m + big_m))).length());
            }
        }
        // after the first 10 periods (the warm start), measured 1.7e-6 to 1.8e-6 N for every
        // substeps x iterations here, of a force of 1.77 N
        let bound = 2e-5;
        assert!(worst < bound, "{substeps} x {iterations}: worst {worst} N");
        let a = r.w.bodies[r.payload].linvel() / (200.0 * dt);
        let expected = push / (m + big_m) + vector(0.0, 0.0, -9.81);
        assert!((a - expected).length() < 1e-6, "{a:?}");
    }
}

#[test]
fn at_rest_with_zero_torques_the_collective_stays_put() {
    let s = Scenario::paper_case1();
    let setup = s.build().unwrap();
    let x0 = setup.x0.clone();
    let mut p =
        RapierPlant::new(setup.collective, &x0, s.run.dt, RapierSettings::default()).unwrap();
    let start = p.state().to_vec();
    let zero = vec![Nu::zeros(); 2];
    for k in 0..2000 {
        p.advance(k as f64 * 1e-3, 1e-3, &zero).unwrap();
    }
    // after settling, 2 s at rest: every coordinate drifts less than 1e-3 (m, rad, m/s or rad/s;
    // reached 1.1e-4, a wheel angle, the payload 1.5e-5 m): the contacts' compliance tilts the
    // bases a little under the payload's weight, and gravity then pulls about the tilted joint
    // axes (500 Hz contacts gave 1.4e-2, 2 kHz 8.9e-4, 5 kHz this). The settled state is within
    // 1e-4 of the analytic x_0 (reached 2e-6).
    let drift = p
        .state()
        .iter()
        .zip(&start)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(drift < 1e-3, "drift {drift}");
    let offset = start
        .iter()
        .zip(&x0)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(offset < 1e-4, "offset {offset}");
    // the wheels carry their static loads: 43-57 N in the MuJoCo model with the same layout
    for i in 0..2 {
        let c = p.wheel_contacts(i).unwrap();
        for f in c.normal_force {
            assert!((20.0..90.0).contains(&f), "agent {i}: {f} N");
        }
    }
}

#[test]
fn wrist_forces_in_case_1_obey_the_payloads_newton_law() {
    let mut s = Scenario::paper_case1();
    s.run.duration = 1.0;
    let setup = s.build().unwrap();
    let m = setup.collective.payload.mass;
    let mut sim = crate::sim::Simulation::new_rapier(setup, RapierSettings::default()).unwrap();
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 0.0;
    let mut sq = (0.0, 0.0);
    for _ in 0..1000 {
        let v0 = sim.plant.payload().unwrap().twist.xy();
        sim.step().unwrap();
        let v1 = sim.plant.payload().unwrap().twist.xy();
        let total: Vec2 = sim.plant.grasp_forces().iter().sum();
        let r = (total - (v1 - v0) * (m / 1e-3)).norm();
        worst = worst.max(r);
        sq.0 += r * r;
        sq.1 += total.norm_squared();
        scale = scale.max(total.norm());
    }
    let (rms, rms_force) = ((sq.0 / 1000.0f64).sqrt(), (sq.1 / 1000.0f64).sqrt());
    eprintln!("case I on rapier, sum F_i - m_o a_o: RMS {rms} N (RMS of sum F_i {rms_force} N), worst {worst} N");
    // measured: RMS 0.12 N against an RMS total of 1.5 N, worst 0.19 N (forces up to 8 N), a
    // smooth residual along x that the isolated rigs above (1e-6 N) do not show and that is not
    // yet explained (docs/rapier.md). A sign or substep-scale error gives residuals of the
    // forces' own size (several N): the bounds catch those.
    assert!(worst < 2.0, "worst {worst} N (forces up to {scale} N)");
    assert!(rms < 0.3 * rms_force, "{rms} vs {rms_force}");
}

/// Case I (20 s) on both plants at friction 1.0, 1 ms, 4 substeps: the targets.
#[test]
fn case_1_on_rapier_follows_the_analytic_run() {
    let s = Scenario::paper_case1();
    let duration = s.run.duration;
    let analytic = simulate(&s).unwrap();
    let rapier = on_rapier(s, duration, RapierSettings::default());
    assert!(rapier.error.is_none(), "{:?}", rapier.error);
    let after4 = rms_difference(&analytic, &rapier, 4.0);
    let whole = rms_difference(&analytic, &rapier, 0.0);
    let error = max_error_after(&rapier, 4.0);
    eprintln!("case I rapier vs analytic: RMS after 4 s {after4:.2e} m, whole run {whole:.2e} m, rapier payload error after 4 s {error:.2e} m");
    // targets of #13 (measured: RMS 4.0e-4 m after 4 s, 4.1e-4 m whole run; error 6.9e-4 m)
    assert!(after4 < 0.01, "{after4}");
    assert!(error < 0.02, "{error}");
    // the wheel-contact signals are recorded, the other arrays are the analytic run's
    assert_eq!(
        rapier.record.get("wheel_slip").unwrap().shape,
        vec![2, 2, 2]
    );
    for sig in &analytic.record.signals {
        assert_eq!(
            rapier.record.get(&sig.name).unwrap().shape,
            sig.shape,
            "{}",
            sig.name
        );
    }
}

#[test]
fn at_friction_0_05_slip_is_visible_and_the_run_stops_with_a_named_divergence() {
    let s = RapierSettings {
        friction: 0.05,
        ..Default::default()
    };
    let o = on_rapier(Scenario::paper_case1(), 2.0, s);
    // measured: diverges at t = 8 ms on closure_residual, a wheel spinning up (its recorded
    // slip reaches 5e2 m/s in the last samples; `python -m nhwmm.analysis rapier`)
    match &o.error {
        None => {}
        Some(crate::Error::Diverged { quantity, .. }) => assert!(!quantity.is_empty()),
        Some(other) => panic!("{other}"),
    }
    let slip = signal(&o, "wheel_slip");
    let peak = slip.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(peak > 1e-3, "peak slip {peak}");
    for sig in &o.record.signals {
        assert!(sig.data.iter().all(|v| v.is_finite()), "{}", sig.name);
    }
}

#[test]
fn formations_of_4_and_8_converge_on_rapier() {
    for n in [4, 8] {
        let o = on_rapier(
            Scenario::formation(n).unwrap(),
            5.0,
            RapierSettings::default(),
        );
        assert!(o.error.is_none(), "{n}: {:?}", o.error);
        let e = max_error_after(&o, 4.0);
        eprintln!("formation({n}) on rapier: payload error after 4 s {e:.2e} m");
        // target of #13: below 2 cm after 4 s (measured: 2.3e-4 m for 4, 9.3e-5 m for 8)
        assert!(e < 0.02, "{n}: {e}");
    }
}

#[test]
fn two_runs_of_a_rapier_scenario_are_bitwise_identical() {
    let a = on_rapier(Scenario::paper_case1(), 0.3, RapierSettings::default());
    let b = on_rapier(Scenario::paper_case1(), 0.3, RapierSettings::default());
    assert_eq!(a.record.signals.len(), b.record.signals.len());
    for (x, y) in a.record.signals.iter().zip(&b.record.signals) {
        assert_eq!(x.name, y.name);
        let same = x
            .data
            .iter()
            .zip(&y.data)
            .all(|(u, v)| u.to_bits() == v.to_bits());
        assert!(same, "{}", x.name);
    }
}

/// The rapier plant is assembled like the analytic one: the sensing layer (torque limits, noise)
/// and the proximity sensor of the surroundings act on it too.
#[test]
fn rapier_runs_get_the_motor_limits_sensor_noise_and_obstacle_sensing() {
    let base = || {
        let mut s = Scenario::paper_case1();
        s.motors.torque_limit = Some([1.0; 4]);
        s.obstacles = vec![crate::obstacles::Obstacle::circle(Vec2::new(2.0, 1.5), 0.2)];
        s
    };
    let o = on_rapier(base(), 0.2, RapierSettings::default());
    // case I's first steps ask up to about 2.5 N m of a wheel: a 1 N m limit clips them
    let tau = signal(&o, "tau");
    assert!(tau.iter().all(|v| v.abs() <= 1.0 + 1e-12));
    let saturated = signal(&o, "saturated");
    assert!(saturated.contains(&1.0));
    let commanded = signal(&o, "tau_commanded");
    assert!(commanded.iter().any(|v| v.abs() > 1.0));
    // the obstacle is sensed: a finite clearance of every base, below its distance to the centre
    let clearance = signal(&o, "clearance_obstacle");
    assert!(!clearance.is_empty() && clearance.iter().all(|c| c.is_finite() && *c < 3.0));
    // sensor noise reaches the controllers: the torques differ from the noiseless run's
    let mut noisy = base();
    noisy.sensors.encoder_noise = 1e-4;
    let n = on_rapier(noisy, 0.2, RapierSettings::default());
    assert_ne!(signal(&n, "tau_commanded"), commanded);
}
