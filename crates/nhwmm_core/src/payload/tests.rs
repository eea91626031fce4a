use super::*;
use crate::math::{Vec2, Vec3};
use crate::testutil::Rng;
use nalgebra::{DMatrix, DVector};

fn polygon(n: usize, radius: f64) -> Vec<Vec2> {
    (0..n)
        .map(|i| crate::math::unit(std::f64::consts::TAU * i as f64 / n as f64) * radius)
        .collect()
}

#[test]
fn g_times_g_inverse_is_identity_and_w_e_is_zero() {
    let mut rng = Rng::new(11);
    for n in 2..=8 {
        let vl = VirtualLinkage::new(&polygon(n, 0.4)).unwrap();
        for _ in 0..5 {
            let psi = rng.uniform(-3.0, 3.0);
            let g = vl.grasp_description_matrix(psi).unwrap();
            let gi = vl.grasp_description_inverse(psi).unwrap();
            let err = (&g * &gi - DMatrix::identity(2 * n, 2 * n)).abs().max();
            assert!(err < 1e-12, "N = {n}: |G G^-1 - I| = {err}");
            let we = vl.grasp_matrix(psi) * vl.internal_force_basis(psi);
            assert!(
                we.abs().max() < 1e-13,
                "N = {n}: |W E| = {}",
                we.abs().max()
            );
        }
    }
}

#[test]
fn two_agent_closed_form() {
    // bar of length l along the payload y axis: tension = half the difference of the forces along it
    let l = 0.4;
    let vl = VirtualLinkage::new(&[Vec2::new(0.0, l / 2.0), Vec2::new(0.0, -l / 2.0)]).unwrap();
    let psi = 0.3;
    let u = crate::math::rotate(psi, Vec2::new(0.0, -1.0)); // from grasp 0 to grasp 1
    let f = [Vec2::new(1.0, 2.0), Vec2::new(-0.5, 3.0)];
    let mut t = [0.0];
    vl.internal_forces(psi, &f, &mut t);
    let expected = 0.5 * (f[1].dot(&u) - f[0].dot(&u));
    assert!((t[0] - expected).abs() < 1e-14, "{} vs {expected}", t[0]);
    // and G's internal row is the same
    let g = vl.grasp_description_matrix(psi).unwrap();
    let fv = DVector::from_column_slice(&[f[0].x, f[0].y, f[1].x, f[1].y]);
    assert!(((&g * fv)[3] - expected).abs() < 1e-14);
}

#[test]
fn internal_forces_match_dense_and_pure_squeeze_reads_back() {
    let mut rng = Rng::new(12);
    for n in 2..=8 {
        let mut pts = polygon(n, 0.5);
        for p in &mut pts {
            *p += Vec2::new(rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05));
        }
        let vl = VirtualLinkage::new(&pts).unwrap();
        let psi = rng.uniform(-3.0, 3.0);
        let forces: Vec<Vec2> = (0..n)
            .map(|_| Vec2::new(rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)))
            .collect();
        let mut t = vec![0.0; vl.n_internal()];
        vl.internal_forces(psi, &forces, &mut t);
        let g = vl.grasp_description_matrix(psi).unwrap();
        let fv = DVector::from_iterator(2 * n, forces.iter().flat_map(|f| [f.x, f.y]));
        let dense = (&g * fv).rows(3, 2 * n - 3).into_owned();
        for m in 0..t.len() {
            assert!(
                (t[m] - dense[m]).abs() < 1e-11,
                "N={n} member {m}: {} vs {}",
                t[m],
                dense[m]
            );
        }
        // a pure squeeze: zero resultant, the set point reads back exactly, also via agent shares
        let set: Vec<f64> = (0..vl.n_internal())
            .map(|_| rng.uniform(-10.0, 10.0))
            .collect();
        let shares: Vec<Vec2> = (0..n)
            .map(|i| vl.agent_share(i, psi, &Vec3::zeros(), &set))
            .collect();
        assert!(vl.resultant(psi, &shares).norm() < 1e-12);
        vl.internal_forces(psi, &shares, &mut t);
        for m in 0..t.len() {
            assert!((t[m] - set[m]).abs() < 1e-12);
        }
    }
}

#[test]
fn agent_shares_equal_dense_inverse() {
    let mut rng = Rng::new(13);
    for n in 2..=8 {
        let vl = VirtualLinkage::new(&polygon(n, 0.7)).unwrap();
        let psi = rng.uniform(-3.0, 3.0);
        let wrench = Vec3::new(
            rng.uniform(-3.0, 3.0),
            rng.uniform(-3.0, 3.0),
            rng.uniform(-1.0, 1.0),
        );
        let int: Vec<f64> = (0..vl.n_internal())
            .map(|_| rng.uniform(-5.0, 5.0))
            .collect();
        let gi = vl.grasp_description_inverse(psi).unwrap();
        let rhs = DVector::from_iterator(2 * n, wrench.iter().copied().chain(int.iter().copied()));
        let dense = gi * rhs;
        for i in 0..n {
            let s = vl.agent_share(i, psi, &wrench, &int);
            assert!((s.x - dense[2 * i]).abs() < 1e-12 && (s.y - dense[2 * i + 1]).abs() < 1e-12);
        }
    }
}

#[test]
fn degenerate_grasps_are_rejected_with_agents_named() {
    assert!(matches!(
        VirtualLinkage::new(&[Vec2::zeros()]),
        Err(crate::Error::TooFewAgents { got: 1 })
    ));
    let e = VirtualLinkage::new(&[
        Vec2::new(0.0, 0.1),
        Vec2::new(0.3, 0.0),
        Vec2::new(0.0, 0.1),
    ])
    .unwrap_err();
    assert!(
        matches!(&e, crate::Error::DegenerateGrasp { agents, .. } if agents == &vec![0, 2]),
        "{e}"
    );
    let e = VirtualLinkage::new(&[
        Vec2::new(0.0, 0.0),
        Vec2::new(0.1, 0.0),
        Vec2::new(0.2, 0.0),
    ])
    .unwrap_err();
    assert!(e.to_string().contains("collinear"), "{e}");
}
