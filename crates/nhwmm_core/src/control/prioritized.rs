//! The strictly prioritized form of the agent's law ([`NullSpaceMode::Prioritized`]; Sentis &
//! Khatib): the end-effector task of eqs. (14)-(15) first, the look-ahead task of eq. (19) in its
//! dynamically consistent null space through the projected Jacobian `J_a N`, with its own
//! operational-space inertia, given the acceleration the primary task produces. Both tasks are
//! met exactly wherever `[J; J_a]` has full rank.
//!
//! [`NullSpaceMode::Prioritized`]: super::NullSpaceMode::Prioritized

use super::operational_space::damped_inverse;
use crate::lanes::Real;
use crate::math::{Ldl, V2, V4};
use crate::model::ReducedTerms;

/// The strictly prioritized law (primary eqs. 14-15, the base task through `J_a N`), computed with
/// the forward halves `Y = L^-1 X^T` of `M~ = L D L^T` so that every `X M~^-1 Z^T` is a weighted
/// product `Y_x^T D^-1 Y_z` and no projector is formed:
///
/// ```text
/// F_1 = Lambda (u - Jdot nu + J M~^-1 h~) + F_ff,  tau_1 = J^T F_1   (F_ff: F_d or F_E)
/// J_a|1 = J_a N = J_a - (J_a M~^-1 J^T) Lambda J
/// F_2 = Lambda_a|1 (u_a - Jdot_a nu - J_a nudot_1),   nudot_1 = M~^-1 (J^T (F_1 - F_E) - h~)
/// tau = tau_1 + J_a|1^T F_2
/// ```
/// Returns the torques and both tasks' condition numbers. Written once over [`Real`]: one
/// agent (`f64`) or four side by side, each lane bitwise what `f64` gives it.
#[inline(always)]
pub fn prioritized_torques<T: Real>(
    chol: &Ldl<4, T>,
    t: &ReducedTerms<T>,
    u: &V2<T>,
    ua: &V2<T>,
    force_feedforward: &V2<T>,
    force_measured: &V2<T>,
    threshold: T,
) -> (V4<T>, T, T) {
    let (j, ja) = (&t.ee.jacobian, &t.lookahead.jacobian);
    let yj = chol.forward_mat(&j.transpose());
    let ya = chol.forward_mat(&ja.transpose());
    let yh = chol.forward(&t.bias);
    let (lambda, ee_condition) = damped_inverse(&chol.weighted(&yj, &yj), threshold);
    let f1 = lambda * (u - t.ee.bias + chol.weighted(&yj, &yh)) + force_feedforward;
    let tau1 = j.transpose() * f1;
    // J_a nudot_1 with L^-1 (J^T (F_1 - F_E) - h~) = Y_J (F_1 - F_E) - y_h
    let y1 = yj * (f1 - force_measured) - yh;
    let ja_nudot1 = chol.weighted(&ya, &y1);
    let coupling = chol.weighted(&ya, &yj) * lambda; // (J_a M~^-1 J^T) Lambda
    let ja1 = ja - coupling * j;
    let y_ja1 = ya - yj * coupling.transpose();
    let (lambda_a, base_condition) = damped_inverse(&chol.weighted(&y_ja1, &y_ja1), threshold);
    let f2 = lambda_a * (ua - t.lookahead.bias - V2::new(ja_nudot1[0], ja_nudot1[1]));
    (tau1 + ja1.transpose() * f2, ee_condition, base_condition)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::OperationalSpace;
    use crate::math::{Chol4, Nu, Vec2};
    use crate::model::{reduced_terms, WmmParams};
    use crate::testutil::Rng;

    /// The prioritized law written with the textbook objects: Lambda, Jbar, the projector N and
    /// the projected Jacobian's own operational-space inertia.
    fn textbook(chol: &Chol4, t: &ReducedTerms, u: &Vec2, ua: &Vec2, fd: &Vec2, fm: &Vec2) -> Nu {
        let (j, ja) = (&t.ee.jacobian, &t.lookahead.jacobian);
        let os = OperationalSpace::new(chol, j, 1e-3);
        let f1 = os.lambda * (u - t.ee.bias) + os.jbar.transpose() * t.bias + fd;
        let tau1 = j.transpose() * f1;
        let nudot1 = chol.solve(&(tau1 - t.bias - j.transpose() * fm));
        let ja1 = ja * os.null_space_projector(j);
        let os2 = OperationalSpace::new(chol, &ja1, 1e-3);
        tau1 + ja1.transpose() * (os2.lambda * (ua - t.lookahead.bias - ja * nudot1))
    }

    #[test]
    fn prioritized_law_equals_the_textbook_form() {
        let p = WmmParams::default();
        let mut rng = Rng::new(41);
        let mut compared = 0;
        let mut worst: f64 = 0.0;
        for _ in 0..300 {
            let (q, nu) = (rng.q(), rng.nu());
            let t = reduced_terms(&p, &q, &nu);
            let chol = Chol4::new(&t.mass).unwrap();
            let mut v2 = || Vec2::new(rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0));
            let (u, ua, fd, fm) = (v2(), v2(), v2(), v2());
            let (fast, _, cond) = prioritized_torques(&chol, &t, &u, &ua, &fd, &fm, 1e-3);
            if cond > 1e3 {
                continue; // damped region: both forms damp the same compliance, compared elsewhere
            }
            let slow = textbook(&chol, &t, &u, &ua, &fd, &fm);
            worst = worst.max((fast - slow).norm() / (1.0 + slow.norm()));
            assert!(
                (fast - slow).norm() < 1e-12 * (1.0 + slow.norm()), // measured: 5.0e-14
                "{fast} vs {slow}"
            );
            compared += 1;
        }
        eprintln!("{compared} of 300 states compared, worst relative difference {worst:e}");
        assert!(compared >= 280, "only {compared} of 300 states compared");
    }

    /// Four agents side by side give each agent bitwise its own torques and condition numbers,
    /// with damped and undamped lanes mixed (a threshold of 0.5 damps most tasks, 1e-3 few).
    #[test]
    fn lanes_are_bitwise_each_agents_own_law() {
        use crate::lanes::{F64x4, Real};
        use crate::math::{M2x4, V2};
        use crate::model::PointKinematics;
        let p = WmmParams::default();
        let mut rng = Rng::new(44);
        let mut damped = 0;
        for trial in 0..100 {
            let mut cases = Vec::new();
            for _ in 0..4 {
                let t = reduced_terms(&p, &rng.q(), &rng.nu());
                let mut v2 = || Vec2::new(rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0));
                cases.push((t, [v2(), v2(), v2(), v2()]));
            }
            let l4 = |f: &dyn Fn(usize) -> f64| F64x4::from_fn(f);
            let point = |pick: &dyn Fn(&ReducedTerms) -> PointKinematics| PointKinematics {
                position: V2::from_fn(|r, _| l4(&|k| pick(&cases[k].0).position[r])),
                jacobian: M2x4::from_fn(|r, c| l4(&|k| pick(&cases[k].0).jacobian[(r, c)])),
                bias: V2::from_fn(|r, _| l4(&|k| pick(&cases[k].0).bias[r])),
            };
            let terms = ReducedTerms::<F64x4> {
                mass: crate::math::M4::from_fn(|r, c| l4(&|k| cases[k].0.mass[(r, c)])),
                bias: crate::math::V4::from_fn(|r, _| l4(&|k| cases[k].0.bias[r])),
                ee: point(&|t| t.ee),
                lookahead: point(&|t| t.lookahead),
                qdot: crate::math::V7::from_fn(|r, _| l4(&|k| cases[k].0.qdot[r])),
            };
            let input = |j: usize| V2::from_fn(|r, _| l4(&|k| cases[k].1[j][r]));
            let (chol, bad) = crate::math::Ldl::<4, F64x4>::factor(&terms.mass);
            assert_eq!(bad, 0);
            let thresholds = [1e-3, 0.5, if trial % 2 == 0 { 0.5 } else { 1e-3 }, 1e-3];
            let threshold = F64x4(thresholds);
            let (tau, ec, bc) = prioritized_torques(
                &chol,
                &terms,
                &input(0),
                &input(1),
                &input(2),
                &input(3),
                threshold,
            );
            for (k, (t, [u, ua, fd, fm])) in cases.iter().enumerate() {
                let chol = Chol4::new(&t.mass).unwrap();
                let (want, want_ec, want_bc) =
                    prioritized_torques(&chol, t, u, ua, fd, fm, thresholds[k]);
                let got = Nu::from_fn(|r, _| tau[r].lane(k));
                assert_eq!(
                    (
                        got.map(f64::to_bits),
                        ec.lane(k).to_bits(),
                        bc.lane(k).to_bits()
                    ),
                    (want.map(f64::to_bits), want_ec.to_bits(), want_bc.to_bits()),
                    "trial {trial}, lane {k}"
                );
                damped += usize::from(want_ec.max(want_bc) * thresholds[k] > 1.0);
            }
        }
        assert!((50..350).contains(&damped), "{damped} of 400 lanes damped");
    }
}
