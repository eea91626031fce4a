//! Checks of one agent's model against itself: the 7-coordinate and the reduced forms, finite
//! differences, and invariants (symmetry, definiteness, constraint satisfaction, power identity).

use super::*;
use crate::math::{Nu, Vec2, Q};
use crate::testutil::Rng;

fn rel(a: f64, scale: f64) -> f64 {
    a / scale.max(1e-300)
}

/// The default parameters, and the same with the centre of mass behind the wheel axle
/// (`cm_offset < 0`): the model holds for either sign.
fn both_cm_signs() -> [WmmParams; 2] {
    let p = WmmParams::default();
    [
        p,
        WmmParams {
            cm_offset: -0.08,
            ..p
        },
    ]
}

fn qdot_of(p: &WmmParams, q: &Q, nu: &Nu) -> Q {
    null_space_basis(p, q) * nu
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    for p in both_cm_signs() {
        mass_matrix_is_symmetric_positive_definite_for(&p);
    }
}

fn mass_matrix_is_symmetric_positive_definite_for(p: &WmmParams) {
    let p = *p;
    let mut rng = Rng::new(1);
    for _ in 0..500 {
        let q = rng.q();
        let m = mass_matrix(&p, &q);
        assert!((m - m.transpose()).norm() < 1e-14 * m.norm());
        let eig = m.symmetric_eigenvalues();
        assert!(eig.min() > 1e-5, "M not positive definite: {eig}");
        let mr = reduced_mass_matrix(&p, &q);
        assert!((mr - mr.transpose()).norm() < 1e-14 * mr.norm());
        assert!(mr.cholesky().is_some());
    }
}

#[test]
fn pfaffian_annihilates_null_space_basis() {
    for p in both_cm_signs() {
        pfaffian_annihilates_null_space_basis_for(&p);
    }
}

fn pfaffian_annihilates_null_space_basis_for(p: &WmmParams) {
    let p = *p;
    let mut rng = Rng::new(2);
    for _ in 0..500 {
        let q = rng.q();
        let a = pfaffian(&p, &q);
        let s = null_space_basis(&p, &q);
        assert!((a * s).norm() < 1e-15, "A S = {}", a * s);
        // the actuated coordinates' rows of S are the identity: S^T E = I
        assert_eq!(
            s.fixed_view::<4, 4>(3, 0).into_owned(),
            crate::math::Mat4::identity()
        );
    }
}

#[test]
fn reduced_terms_equal_projection_of_full_terms() {
    for p in both_cm_signs() {
        reduced_terms_equal_projection_of_full_terms_for(&p);
    }
}

fn reduced_terms_equal_projection_of_full_terms_for(p: &WmmParams) {
    let p = *p;
    let mut rng = Rng::new(3);
    for _ in 0..300 {
        let (q, nu) = (rng.q(), rng.nu());
        let s = null_space_basis(&p, &q);
        let qd = s * nu;
        let sd = null_space_basis_dot(&p, &q, qd[2]);
        let m = mass_matrix(&p, &q);
        let v = bias_forces(&p, &q, &qd);
        let t = reduced_terms(&p, &q, &nu);
        let mr = s.transpose() * m * s;
        let hr = s.transpose() * (m * sd * nu + v);
        assert!(rel((mr - t.mass).norm(), mr.norm()) < 1e-13);
        assert!(
            rel((hr - t.bias).norm(), hr.norm()) < 1e-12,
            "{hr} vs {}",
            t.bias
        );
    }
}

#[test]
fn sdot_matches_finite_difference() {
    for p in both_cm_signs() {
        sdot_matches_finite_difference_for(&p);
    }
}

fn sdot_matches_finite_difference_for(p: &WmmParams) {
    let p = *p;
    let mut rng = Rng::new(4);
    let eps = 1e-6;
    for _ in 0..100 {
        let (q, nu) = (rng.q(), rng.nu());
        let qd = qdot_of(&p, &q, &nu);
        let fd = (null_space_basis(&p, &(q + qd * eps)) - null_space_basis(&p, &(q - qd * eps)))
            / (2.0 * eps);
        let sd = null_space_basis_dot(&p, &q, qd[2]);
        assert!((fd - sd).norm() < 1e-8 * (1.0 + sd.norm()));
    }
}

#[test]
fn jacobians_and_bias_match_finite_differences() {
    for p in both_cm_signs() {
        jacobians_and_bias_match_finite_differences_for(&p);
    }
}

fn jacobians_and_bias_match_finite_differences_for(p: &WmmParams) {
    let p = *p;
    let mut rng = Rng::new(5);
    let eps = 1e-6;
    for _ in 0..100 {
        let (q, nu) = (rng.q(), rng.nu());
        let qd = qdot_of(&p, &q, &nu);
        for f in [end_effector, lookahead_point] {
            let k = f(&p, &q, &nu);
            // position derivative along the feasible motion = J nu
            let vel_fd = (f(&p, &(q + qd * eps), &nu).position
                - f(&p, &(q - qd * eps), &nu).position)
                / (2.0 * eps);
            assert!((vel_fd - k.jacobian * nu).norm() < 1e-8);
            // Jdot nu = d/dt (J nu) with nu held fixed
            let jv = |qq: &Q| f(&p, qq, &nu).jacobian * nu;
            let acc_fd = (jv(&(q + qd * eps)) - jv(&(q - qd * eps))) / (2.0 * eps);
            assert!(
                (acc_fd - k.bias).norm() < 1e-7 * (1.0 + k.bias.norm()),
                "{acc_fd} vs {}",
                k.bias
            );
        }
    }
}

#[test]
fn full_bias_matches_lagrangian_finite_difference() {
    // V = Mdot qdot - 1/2 d/dq (qdot^T M qdot), from the Lagrangian T = 1/2 qdot^T M(q) qdot.
    for p in both_cm_signs() {
        full_bias_matches_lagrangian_finite_difference_for(&p);
    }
}

fn full_bias_matches_lagrangian_finite_difference_for(p: &WmmParams) {
    let p = *p;
    let mut rng = Rng::new(6);
    let eps = 1e-6;
    for _ in 0..100 {
        let (q, qd) = (rng.q(), rng.qdot());
        let mdot =
            (mass_matrix(&p, &(q + qd * eps)) - mass_matrix(&p, &(q - qd * eps))) / (2.0 * eps);
        let mut grad = Q::zeros();
        for i in 0..7 {
            let mut dq = Q::zeros();
            dq[i] = eps;
            let tp = 0.5 * qd.dot(&(mass_matrix(&p, &(q + dq)) * qd));
            let tm = 0.5 * qd.dot(&(mass_matrix(&p, &(q - dq)) * qd));
            grad[i] = (tp - tm) / (2.0 * eps);
        }
        let v_fd = mdot * qd - grad;
        let v = bias_forces(&p, &q, &qd);
        assert!((v_fd - v).norm() < 1e-6 * (1.0 + v.norm()), "{v_fd} vs {v}");
    }
}

#[test]
fn power_identity_of_reduced_dynamics() {
    // nu . h~ = 1/2 nu . (dM~/dt) nu  (the reduced Coriolis matrix makes M~dot - 2C skew)
    for p in both_cm_signs() {
        power_identity_of_reduced_dynamics_for(&p);
    }
}

fn power_identity_of_reduced_dynamics_for(p: &WmmParams) {
    let p = *p;
    let mut rng = Rng::new(7);
    let eps = 1e-6;
    for _ in 0..100 {
        let (q, nu) = (rng.q(), rng.nu());
        let qd = qdot_of(&p, &q, &nu);
        let mdot = (reduced_mass_matrix(&p, &(q + qd * eps))
            - reduced_mass_matrix(&p, &(q - qd * eps)))
            / (2.0 * eps);
        let lhs = nu.dot(&reduced_bias(&p, &q, &nu));
        let rhs = 0.5 * nu.dot(&(mdot * nu));
        assert!(
            (lhs - rhs).abs() < 1e-6 * (1.0 + lhs.abs()),
            "{lhs} vs {rhs}"
        );
    }
}

#[test]
fn lookahead_jacobian_determinant() {
    for p in both_cm_signs() {
        lookahead_jacobian_determinant_for(&p);
    }
}

fn lookahead_jacobian_determinant_for(p: &WmmParams) {
    let p = *p;
    let mut rng = Rng::new(8);
    for _ in 0..50 {
        let phi = lookahead_jacobian(&p, &rng.q());
        let expected = -p.wheel_radius.powi(2) * (p.lookahead + p.cm_offset) / (2.0 * p.half_track);
        assert!((phi.determinant() - expected).abs() < 1e-15);
    }
}

#[test]
fn inverse_kinematics_reaches_target() {
    for p in both_cm_signs() {
        inverse_kinematics_reaches_target_for(&p);
    }
}

/// The arm's joints (read off the base-frame kinematics, as the plant records them) are the
/// shoulder `base + a (cos phi, sin phi)` and the elbow `+ l_1 (cos(phi + theta_1), sin(...))`,
/// and the end-effector is `l_2` from the elbow along `phi + theta_1 + theta_2`. Reaches 4.4e-16
/// m over these configurations; the bound is 5e-15 m.
#[test]
fn arm_joints_are_the_shoulder_and_the_elbow() {
    let p = WmmParams::default();
    let mut rng = Rng::new(12);
    let mut worst: f64 = 0.0;
    for _ in 0..500 {
        let q = rng.q();
        let (shoulder, elbow) = arm_joints(&p, &q);
        let base = Vec2::new(q[0], q[1]);
        let s = base + crate::math::unit(q[2]) * p.mount_offset;
        let e = s + crate::math::unit(q[2] + q[5]) * p.link1_length;
        let ee = e + crate::math::unit(q[2] + q[5] + q[6]) * p.link2_length;
        let ee_model = end_effector(&p, &q, &Nu::zeros()).position;
        worst = worst
            .max((shoulder - s).amax())
            .max((elbow - e).amax())
            .max((ee_model - ee).amax());
    }
    println!("arm joints: worst {worst:.1e} m");
    assert!(worst < 5e-15, "{worst:e}");
}

fn inverse_kinematics_reaches_target_for(p: &WmmParams) {
    let p = *p;
    let mut rng = Rng::new(9);
    for _ in 0..200 {
        let base = (
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-3.0, 3.0),
        );
        let shoulder = Vec2::new(base.0, base.1) + crate::math::unit(base.2) * p.mount_offset;
        let r = rng.uniform(0.2, 0.85);
        let target = shoulder + crate::math::unit(rng.uniform(-3.0, 3.0)) * r;
        for elbow in [1.0, -1.0] {
            let (t1, t2) = arm_inverse_kinematics(&p, base, target, elbow, 0).unwrap();
            let q = Q::from_column_slice(&[base.0, base.1, base.2, 0.0, 0.0, t1, t2]);
            let ee = end_effector(&p, &q, &Nu::zeros()).position;
            assert!((ee - target).norm() < 1e-12);
            assert!(t2 * elbow >= 0.0);
        }
    }
    let far = Vec2::new(5.0, 0.0);
    assert!(matches!(
        arm_inverse_kinematics(&p, (0.0, 0.0, 0.0), far, 1.0, 3),
        Err(crate::Error::Unreachable { agent: 3, .. })
    ));
}

#[test]
fn invalid_parameters_are_named() {
    let p = WmmParams {
        link2_mass: -1.0,
        ..Default::default()
    };
    let e = p.validate().unwrap_err();
    assert!(e.to_string().contains("link2_mass"), "{e}");
    let p = WmmParams {
        base_inertia: f64::NAN,
        ..Default::default()
    };
    assert!(p
        .validate()
        .unwrap_err()
        .to_string()
        .contains("base_inertia"));
    let mut p = WmmParams::default();
    assert!(p.set("link3_mass", 1.0).is_err());
    p.set("half_track", 0.2).unwrap();
    assert_eq!(p.half_track, 0.2);
    assert!(WmmParams::default().validate().is_ok());
}

#[test]
fn unicycle_map_satisfies_the_rolling_constraints() {
    // r thetadot_R = v + b omega, r thetadot_L = v - b omega (rows 2-3 of eq. 10), and S(q) moves
    // the base CM with speed v along the heading and turns it at omega
    let mut rng = Rng::new(17);
    let mut worst: f64 = 0.0;
    for p in both_cm_signs() {
        for scale in [0.5, 1.0, 3.0] {
            let p = WmmParams {
                wheel_radius: p.wheel_radius * scale,
                half_track: p.half_track / scale,
                ..p
            };
            let map = UnicycleMap::new(&p);
            for _ in 0..200 {
                let (q, nu) = (rng.q(), rng.nu());
                let (v, w) = (map.forward_speed(&nu), map.yaw_rate(&nu));
                let qd = qdot_of(&p, &q, &nu);
                let h = crate::math::unit(q[2]);
                let errs = [
                    p.wheel_radius * nu[0] - (v + p.half_track * w),
                    p.wheel_radius * nu[1] - (v - p.half_track * w),
                    h.dot(&Vec2::new(qd[0], qd[1])) - v,
                    qd[2] - w,
                ];
                for e in errs {
                    worst = worst.max(e.abs() / (1.0 + nu.norm()));
                    assert!(e.abs() < 3e-15 * (1.0 + nu.norm()), "{errs:?}"); // measured: 2.8e-16
                }
            }
        }
    }
    eprintln!("worst relative residual {worst:e}");
}
