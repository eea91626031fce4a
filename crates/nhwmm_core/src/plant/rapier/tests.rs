//! Tests of the rapier plant.

use crate::plant::{PlantChoice, RapierSettings};
use crate::scenario::Scenario;
use crate::sim::{simulate, Outcome};

fn run(mut s: Scenario, duration: f64, settings: Option<RapierSettings>) -> Outcome {
    s.run.duration = duration;
    if let Some(r) = settings {
        s.plant = PlantChoice::Rapier(r);
    }
    simulate(&s).unwrap()
}

/// Payload position error |p - p_d| per sample, and t.
fn payload_error(o: &Outcome) -> (Vec<f64>, Vec<f64>) {
    let t = o.record.get("t").unwrap().data.clone();
    let p = &o.record.get("payload_pose").unwrap().data;
    let d = &o.record.get("payload_pose_desired").unwrap().data;
    let e = (0..t.len())
        .map(|k| ((p[3 * k] - d[3 * k]).powi(2) + (p[3 * k + 1] - d[3 * k + 1]).powi(2)).sqrt())
        .collect();
    (t, e)
}

#[test]
fn explore_case1() {
    let dur = 4.0;
    let a = run(Scenario::paper_case1(), dur, None);
    let v: Vec<f64> = std::env::var("NHWMM_EXPLORE").unwrap_or("1,4,4".into()).split(',').map(|x| x.parse().unwrap()).collect();
    for (mu, sub, it) in [(v[0], v[1] as usize, v[2] as usize)] {
        let r = run(Scenario::paper_case1(), dur, Some(RapierSettings { friction: mu, substeps: sub, iterations: it }));
        println!("error: {:?} steps {}", r.error, r.steps);
        let (t, er) = payload_error(&r);
        let (_, ea) = payload_error(&a);
        let pa = &a.record.get("payload_pose").unwrap().data;
        let pr = &r.record.get("payload_pose").unwrap().data;
        let n = er.len().min(ea.len());
        let mut sum = 0.0;
        let sum4 = (0.0, 0);
        for k in 0..n {
            let d2 = (pa[3 * k] - pr[3 * k]).powi(2) + (pa[3 * k + 1] - pr[3 * k + 1]).powi(2);
            sum += d2;
        }
        for k in (0..n).step_by(200) {
            let cl = &r.record.get("closure_residual").unwrap().data;
            let gf = &r.record.get("grasp_force").unwrap().data;
            let ga = &a.record.get("grasp_force").unwrap().data;
            println!("t {:.2} err_r {:.5} err_a {:.5} closure {:.2e} {:.2e} F_r {:.2} {:.2} F_a {:.2} {:.2}", t[k], er[k], ea[k], cl[2*k], cl[2*k+1], gf[4*k], gf[4*k+1], ga[4*k], ga[4*k+1]);
        }
        let _ = sum4;
        println!("mu {mu} sub {sub} it {it}: rms diff {:.5}", (sum / n as f64).sqrt());
    }
}

#[test]
fn explore_steps() {
    use crate::sim::{Simulation};
    use crate::plant::Plant;
    let s = Scenario::paper_case1();
    let v: Vec<f64> = std::env::var("NHWMM_EXPLORE").unwrap_or("1,4,4".into()).split(',').map(|x| x.parse().unwrap()).collect();
    let set = RapierSettings { friction: v[0], substeps: v[1] as usize, iterations: v[2] as usize };
    let mut sim = Simulation::new_rapier(s.build().unwrap(), set).unwrap();
    for k in 0..12 {
        let r = sim.step();
        let p = &sim.plant;
        let t0 = p.truth(0);
        let t1 = p.truth(1);
        println!("{k} {:?} cl {:.2e} {:.2e} q0 {:?} tau {:?} F {:?}", r.is_ok(), t0.closure_residual, t1.closure_residual, t0.q.as_slice(), sim.torques()[0].as_slice(), p.grasp_forces());
        let w = p.world();
        let b = &w.physics.bodies;
        let a = &w.agents[0];
        println!("   contacts {:?}", p.wheel_contacts(0));
        println!("   base z {:.5} link2 z {:.5} payload z {:.5} wheel z {:.5}", b[a.base].translation().z, b[a.link2].translation().z, b[w.payload].translation().z, b[a.wheels[0]].translation().z);
        if r.is_err() { break; }
    }
}

/// A payload of mass m hung from a fixed "link" by the two grasp joints of the plant (a revolute
/// joint at one end, a horizontal-only pin at the other), pushed by a known horizontal force.
mod readout {
    use crate::plant::rapier::build::integration_parameters;
    use crate::plant::rapier::convert::vector;
    use crate::plant::rapier::sensors::joint_impulse;
    use crate::plant::RapierSettings;
    use rapier3d_f64::dynamics::*;
    use rapier3d_f64::math::Vector;
    use rapier3d_f64::pipeline::PhysicsWorld;

    pub struct Rig {
        pub w: PhysicsWorld,
        pub payload: RigidBodyHandle,
        pub joints: [ImpulseJointHandle; 2],
    }

    /// `holder` dynamic-or-kinematic body at the origin; payload of `m` kg with grasps at +-0.4 m along x.
    pub fn rig(m: f64, kinematic: bool, dt: f64, s: &RapierSettings) -> Rig {
        let mut w = PhysicsWorld::new();
        w.gravity = vector(0.0, 0.0, -9.81);
        w.integration_parameters = integration_parameters(dt, s);
        let holder = w.insert_body(if kinematic {
            RigidBodyBuilder::kinematic_velocity_based()
        } else {
            RigidBodyBuilder::fixed()
        });
        let payload = w.insert_body(
            RigidBodyBuilder::dynamic()
                .translation(vector(0.0, 0.0, 0.3))
                .additional_mass_properties(MassProperties::new(Vector::ZERO, m, vector(0.1, 0.1, 0.2)))
                .can_sleep(false),
        );
        let j0 = w.insert_impulse_joint(
            holder,
            payload,
            RevoluteJointBuilder::new(Vector::Z)
                .local_anchor1(vector(0.4, 0.0, 0.3))
                .local_anchor2(vector(0.4, 0.0, 0.0)),
        );
        let j1 = w.insert_impulse_joint(
            holder,
            payload,
            GenericJointBuilder::new(JointAxesMask::LIN_Y | JointAxesMask::LIN_Z)
                .local_axis1(Vector::Z)
                .local_axis2(Vector::Z)
                .local_anchor1(vector(-0.4, 0.0, 0.3))
                .local_anchor2(vector(-0.4, 0.0, 0.0)),
        );
        Rig { w, payload, joints: [j0, j1] }
    }
}

#[test]
fn explore_readout() {
    use crate::plant::rapier::sensors::joint_impulse;
    use crate::plant::rapier::convert::vector;
    for (sub, it) in [(1, 1), (1, 4), (4, 4), (4, 1), (2, 8)] {
        let s = RapierSettings { friction: 1.0, substeps: sub, iterations: it };
        let dt = 1e-3;
        let mut r = readout::rig(2.0, false, dt, &s);
        let mut last = [vector(0.0, 0.0, 0.0); 2];
        for _ in 0..200 {
            r.w.bodies[r.payload].reset_forces(true);
            r.w.bodies[r.payload].add_force(vector(3.0, -5.0, 0.0), true);
            for _ in 0..sub {
                r.w.step();
            }
            last = [joint_impulse(&r.w, r.joints[0]), joint_impulse(&r.w, r.joints[1])];
        }
        let hstep = dt / sub as f64;
        println!("sub {sub} it {it}: J0/hstep {:?} J1/hstep {:?}  (expect sum (-3, 5, 19.62))", last[0] / hstep, last[1] / hstep);
    }
}
