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
        let (psi, err) = share_error(&vl, &mut rng);
        assert!(err < 1e-12, "N = {n}: {err} (psi {psi})");
    }
}

/// The largest component difference between the agents' shares of eq. (6) and the dense
/// `G^-1 [F_o; F_int]` for a random heading, wrench and tensions (returns the heading too).
fn share_error(vl: &VirtualLinkage, rng: &mut Rng) -> (f64, f64) {
    let n = vl.len();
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
    let mut worst: f64 = 0.0;
    for i in 0..n {
        let s = vl.agent_share(i, psi, &wrench, &int);
        worst = worst
            .max((s.x - dense[2 * i]).abs())
            .max((s.y - dense[2 * i + 1]).abs());
    }
    (psi, worst)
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

/// Grasp points of `Scenario::formation(n)`.
fn formation_grasps(n: usize) -> Vec<Vec2> {
    crate::scenario::Scenario::formation(n)
        .unwrap()
        .agents
        .iter()
        .map(|a| a.grasp)
        .collect()
}

/// A random permutation of 0..n (Fisher-Yates).
fn permutation(rng: &mut Rng, n: usize) -> Vec<usize> {
    let mut p: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        p.swap(i, j);
    }
    p
}

/// cond(E) by a dense SVD.
fn dense_condition(vl: &VirtualLinkage) -> f64 {
    let s = vl.internal_force_basis(0.3).singular_values();
    s.max() / s.min()
}

#[test]
fn member_set_does_not_depend_on_the_numbering() {
    let mut rng = Rng::new(21);
    let mut layouts: Vec<Vec<Vec2>> = [3, 4, 8, 9, 32, 33]
        .iter()
        .map(|&n| formation_grasps(n))
        .collect();
    for n in [5, 12, 40] {
        layouts.push(
            (0..n)
                .map(|_| Vec2::new(rng.uniform(-1.0, 1.0), rng.uniform(-0.5, 0.5)))
                .collect(),
        );
    }
    for pts in &layouts {
        let n = pts.len();
        let pairs = |vl: &VirtualLinkage, label: &[usize]| {
            let mut s: Vec<(usize, usize)> = vl
                .members()
                .iter()
                .map(|m| (label[m.a].min(label[m.b]), label[m.a].max(label[m.b])))
                .collect();
            s.sort();
            s
        };
        let reference = pairs(
            &VirtualLinkage::new(pts).unwrap(),
            &(0..n).collect::<Vec<_>>(),
        );
        assert_eq!(reference.len(), 2 * n - 3);
        for _ in 0..5 {
            // agent j of the permuted layout holds grasp point perm[j]
            let perm = permutation(&mut rng, n);
            let permuted: Vec<Vec2> = perm.iter().map(|&k| pts[k]).collect();
            let vl = VirtualLinkage::new(&permuted).unwrap();
            assert_eq!(pairs(&vl, &perm), reference, "N = {n}");
            assert_eq!(vl.centroid(), VirtualLinkage::new(pts).unwrap().centroid());
        }
    }
}

#[test]
fn truss_is_statically_determinate_with_logarithmic_degree() {
    for n in [2, 3, 8, 33, 256, 1000, 1024, 4096] {
        let vl = VirtualLinkage::new(&formation_grasps(n)).unwrap();
        assert_eq!(vl.n_internal(), 2 * n - 3);
        let mut degree = vec![0; n];
        for m in vl.members() {
            assert!(m.a < m.b);
            degree[m.a] += 1;
            degree[m.b] += 1;
        }
        let max = *degree.iter().max().unwrap();
        println!("formation({n}): largest node degree {max}");
        // measured: 5 (N = 8), 9 (33), 13 (256), 19 (1024), 21 (4096)
        assert!(
            max as f64 <= 2.0 * (n as f64).log2() + 2.0,
            "N = {n}: degree {max}"
        );
        if n > 2 && n <= 256 {
            // full column rank: G G^-1 = I
            let g = vl.grasp_description_matrix(0.0).unwrap();
            let gi = vl.grasp_description_inverse(0.0).unwrap();
            let err = (&g * &gi - DMatrix::identity(2 * n, 2 * n)).abs().max();
            assert!(err < 1e-9, "N = {n}: |G G^-1 - I| = {err}");
        }
    }
}

#[test]
fn condition_number_equals_dense_svd() {
    let mut rng = Rng::new(22);
    let mut layouts: Vec<Vec<Vec2>> = [2, 3, 4, 8, 15, 32, 64]
        .iter()
        .map(|&n| formation_grasps(n))
        .collect();
    for n in [3, 6, 11, 20] {
        layouts.push(
            (0..n)
                .map(|_| Vec2::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)))
                .collect(),
        );
    }
    for pts in &layouts {
        let vl = VirtualLinkage::new(pts).unwrap();
        let (fast, dense) = (vl.condition_number(), dense_condition(&vl));
        let rel = (fast - dense).abs() / dense;
        println!(
            "N = {:4}: cond(E) {fast:.6} (dense {dense:.6}, rel {rel:.1e})",
            pts.len()
        );
        assert!(rel < 1e-9, "N = {}: {fast} vs {dense}", pts.len());
    }
}

#[test]
fn formation_truss_stays_well_conditioned() {
    // cond(E) on formation(n): measured 1.41, 5.58, 22.2, 45.5, 146 (about 4.5 sqrt(N)); the
    // chain (1,2), (k-2,k), (k-1,k) it replaced reached 3.3e3 at N = 32 and 1.1e8 at N = 1024
    for n in [3, 8, 32, 128, 1024] {
        let c = VirtualLinkage::new(&formation_grasps(n))
            .unwrap()
            .condition_number();
        println!("formation({n}): cond(E) = {c:.3}");
        assert!(c < 2.0 + 6.0 * (n as f64).sqrt(), "N = {n}: cond(E) = {c}");
    }
}

#[test]
fn even_squeeze_of_a_symmetric_layout_is_exact() {
    for n in [2, 3, 8, 9, 64] {
        let vl = VirtualLinkage::new(&formation_grasps(n)).unwrap();
        let (t, dropped) = vl.squeeze_tensions(5.0);
        assert!(dropped < 1e-12, "N = {n}: dropped {dropped}");
        let c = vl.centroid();
        for (i, g) in vl.grasps().iter().enumerate() {
            let f = vl.agent_share(i, 0.0, &Vec3::zeros(), &t);
            let want = -(g - c).normalize() * 5.0;
            assert!(
                (f - want).norm() < 1e-11,
                "N = {n} agent {i}: {f} vs {want}"
            );
        }
    }
    // two agents: squeeze s is tension -s
    let vl = VirtualLinkage::new(&[Vec2::new(0.0, 0.2), Vec2::new(0.0, -0.2)]).unwrap();
    assert_eq!(vl.squeeze_tensions(5.0).0, vec![-5.0]);
}

#[test]
fn uneven_squeeze_drops_only_its_resultant() {
    // an asymmetric layout: the tensions are the least-squares fit, E t = P f
    let mut rng = Rng::new(23);
    let pts: Vec<Vec2> = (0..7)
        .map(|_| Vec2::new(rng.uniform(-1.0, 1.0), rng.uniform(-0.6, 0.6)))
        .collect();
    let vl = VirtualLinkage::new(&pts).unwrap();
    let (t, dropped) = vl.squeeze_tensions(4.0);
    let c = vl.centroid();
    let f = DVector::from_iterator(
        14,
        pts.iter().flat_map(|g| {
            let u = -(g - c).normalize() * 4.0;
            [u.x, u.y]
        }),
    );
    let w = vl.grasp_matrix(0.0);
    let p = DMatrix::identity(14, 14)
        - w.transpose() * (&w * w.transpose()).try_inverse().unwrap() * &w;
    let e = vl.internal_force_basis(0.0);
    let err = (&e * DVector::from_column_slice(&t) - &p * &f).abs().max();
    assert!(err < 1e-11, "|E t - P f| = {err}");
    let want = (&f - &p * &f).norm() / f.norm();
    assert!(
        dropped > 1e-3 && (dropped - want).abs() < 1e-12,
        "{dropped} vs {want}"
    );
}

#[test]
fn agent_shares_equal_dense_inverse_for_any_numbering() {
    let mut rng = Rng::new(24);
    for n in [3, 8, 9, 33] {
        let pts = formation_grasps(n);
        let perm = permutation(&mut rng, n);
        let permuted: Vec<Vec2> = perm.iter().map(|&k| pts[k]).collect();
        let vl = VirtualLinkage::new(&permuted).unwrap();
        let (psi, err) = share_error(&vl, &mut rng);
        assert!(err < 1e-11, "N = {n}: shares vs dense G^-1 {err}");
        // and the O(N) read-out is the dense G's internal rows
        let forces: Vec<Vec2> = (0..n)
            .map(|_| Vec2::new(rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)))
            .collect();
        let mut t = vec![0.0; vl.n_internal()];
        vl.internal_forces(psi, &forces, &mut t);
        let g = vl.grasp_description_matrix(psi).unwrap();
        let fv = DVector::from_iterator(2 * n, forces.iter().flat_map(|f| [f.x, f.y]));
        let d = (&g * fv).rows(3, 2 * n - 3).into_owned();
        let err = (DVector::from_column_slice(&t) - d).abs().max();
        assert!(err < 1e-10, "N = {n}: read-out vs dense {err}");
    }
}

#[test]
fn nearly_collinear_grasps_are_refused_with_their_angle() {
    // four grasps on a line bent by 1e-8 rad: refused, the message gives the angle
    let pts: Vec<Vec2> = (0..4)
        .map(|i| Vec2::new(0.2 * i as f64, 1e-9 * (i * i) as f64))
        .collect();
    let e = VirtualLinkage::new(&pts).unwrap_err();
    assert!(
        matches!(e, crate::Error::DegenerateGrasp { .. })
            && e.to_string().contains("rad from parallel"),
        "{e}"
    );
    // bent by 0.1: accepted, the bracing sine reports how close it is
    let pts: Vec<Vec2> = (0..4)
        .map(|i| Vec2::new(0.2 * i as f64, 0.05 * (i * i) as f64))
        .collect();
    let vl = VirtualLinkage::new(&pts).unwrap();
    assert!(
        vl.min_bracing_sine() > 1e-3 && vl.min_bracing_sine() < 0.5,
        "{}",
        vl.min_bracing_sine()
    );
}

#[test]
fn thin_layouts_take_the_fallback_pair_and_stay_rigid() {
    // grasps on an ellipse 20 times longer than wide: the default pair of some steps is nearly
    // parallel, the fallback picks a better-braced one; the truss stays rigid
    let mut rng = Rng::new(25);
    for n in [6, 12, 40] {
        let pts: Vec<Vec2> = (0..n)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / n as f64 + 0.1;
                Vec2::new(a.cos(), 0.05 * a.sin())
            })
            .collect();
        let vl = VirtualLinkage::new(&pts).unwrap();
        let g = vl.grasp_description_matrix(0.4).unwrap();
        let gi = vl.grasp_description_inverse(0.4).unwrap();
        let err = (&g * &gi - DMatrix::identity(2 * n, 2 * n)).abs().max();
        println!(
            "ellipse N = {n}: least bracing sine {:.3}, cond(E) {:.1}",
            vl.min_bracing_sine(),
            vl.condition_number()
        );
        assert!(err < 1e-9, "N = {n}: |G G^-1 - I| = {err}");
        assert!(vl.min_bracing_sine() > 0.01, "N = {n}");
        // and it does not depend on the numbering
        let perm = permutation(&mut rng, n);
        let permuted: Vec<Vec2> = perm.iter().map(|&k| pts[k]).collect();
        let mut a: Vec<(usize, usize)> = VirtualLinkage::new(&permuted)
            .unwrap()
            .members()
            .iter()
            .map(|m| (perm[m.a].min(perm[m.b]), perm[m.a].max(perm[m.b])))
            .collect();
        let mut b: Vec<(usize, usize)> = vl.members().iter().map(|m| (m.a, m.b)).collect();
        a.sort();
        b.sort();
        assert_eq!(a, b, "N = {n}");
    }
}
