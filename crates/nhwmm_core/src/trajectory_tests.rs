//! Derivatives against finite differences, continuity at the joints, the waypoint limits.

use super::*;
use crate::control::PayloadReference;

fn square_turn() -> Waypoints {
    let pts = [(0.5, 0.0), (1.0, 0.0), (1.0, 0.5), (1.5, 0.6)];
    Waypoints::new(
        pts.iter().map(|&(x, y)| Vec2::new(x, y)).collect(),
        0.1,
        0.05,
        "reference",
    )
    .unwrap()
}

fn sampled() -> (Samples, CubicSpline) {
    let t: Vec<f64> = (0..9)
        .map(|i| 0.7 * i as f64 + 0.1 * (i * i) as f64)
        .collect();
    let x: Vec<f64> = t.iter().map(|t| 0.5 + 0.1 * t + 0.02 * t.sin()).collect();
    let y: Vec<f64> = t.iter().map(|t| 0.2 * (0.5 * t).sin()).collect();
    let psi: Vec<f64> = t.iter().map(|t| 0.3 * (0.4 * t).cos()).collect();
    (
        Samples::new(&t, &x, &y, "reference").unwrap(),
        CubicSpline::new(&t, &psi, EndCondition::Natural),
    )
}

/// Every kind with a heading; the times avoid the spline knots (where the jerk steps).
fn cases() -> Vec<(&'static str, PayloadReference, Vec<f64>)> {
    let line = LineSine {
        phase: Vec2::new(0.3, -1.1),
        amplitude: Vec2::new(0.1, 0.25),
        ..LineSine::paper()
    };
    let arc = CircularArc {
        center: Vec2::new(1.0, -0.5),
        radius: 0.8,
        start_angle: 0.4,
        angular_speed: -0.3,
    };
    let w = square_turn();
    let wt: Vec<f64> = w
        .times()
        .windows(2)
        .flat_map(|k| [0.23, 0.5, 0.81].map(|f| k[0] + f * (k[1] - k[0])))
        .collect();
    let (s, psi) = sampled();
    let st: Vec<f64> = s
        .columns()
        .0
        .windows(2)
        .flat_map(|k| [0.31, 0.77].map(|f| k[0] + f * (k[1] - k[0])))
        .collect();
    let times: Vec<f64> = (0..40).map(|i| 0.37 + 0.5 * i as f64).collect();
    let rate = Heading::Rate {
        heading: 0.2,
        rate: 0.15,
    };
    let tangent = Heading::Tangent { offset: 0.5 };
    vec![
        (
            "line_sine rate",
            PayloadReference {
                position: Path::LineSine(line),
                heading: rate.clone(),
            },
            times.clone(),
        ),
        (
            "line_sine tangent",
            PayloadReference {
                position: Path::LineSine(line),
                heading: tangent.clone(),
            },
            times.clone(),
        ),
        (
            "arc tangent",
            PayloadReference {
                position: Path::Arc(arc),
                heading: tangent.clone(),
            },
            times.clone(),
        ),
        (
            "arc rate",
            PayloadReference {
                position: Path::Arc(arc),
                heading: rate,
            },
            times,
        ),
        (
            "waypoints tangent",
            PayloadReference {
                position: Path::Waypoints(w),
                heading: tangent.clone(),
            },
            wt,
        ),
        (
            "samples sampled",
            PayloadReference {
                position: Path::Samples(s.clone()),
                heading: Heading::Sampled(psi),
            },
            st.clone(),
        ),
        (
            "samples tangent",
            PayloadReference {
                position: Path::Samples(s),
                heading: tangent,
            },
            st,
        ),
    ]
}

/// Largest |analytic - central difference| of velocity, acceleration and jerk of the pose
/// (x, y, psi), over the case's times.
fn fd_errors(r: &PayloadReference, times: &[f64]) -> [f64; 3] {
    let h = 1e-5;
    let mut e = [0.0f64; 3];
    for &t in times {
        let (a, b, c) = (r.at(t - h), r.at(t), r.at(t + h));
        let (pa, pc) = (a.pose, c.pose);
        e[0] = e[0].max(((pc - pa) / (2.0 * h) - b.twist).amax());
        e[1] = e[1].max(((c.twist - a.twist) / (2.0 * h) - b.acceleration).amax());
        let (ja, jb, jc) = (
            r.position.at_with_jerk(t - h).0,
            r.position.at_with_jerk(t).1,
            r.position.at_with_jerk(t + h).0,
        );
        e[2] = e[2].max(((jc.acceleration - ja.acceleration) / (2.0 * h) - jb).amax());
    }
    e
}

#[test]
fn derivatives_match_finite_differences_for_every_kind() {
    // measured (h = 1e-5): 4.4e-9 for the tangent heading's psi'' on line_sine, below 5.4e-10
    // for every other kind and derivative (pose units per s^k)
    for (name, r, times) in cases() {
        let e = fd_errors(&r, &times);
        println!(
            "{name}: |v - fd| {:.1e}, |a - fd| {:.1e}, |j - fd| {:.1e}",
            e[0], e[1], e[2]
        );
        for x in e {
            assert!(x < 5e-8, "{name}: {e:?}");
        }
    }
}

#[test]
fn acceleration_is_continuous_at_waypoints_and_samples() {
    let (s, psi) = sampled();
    let w = square_turn();
    let eps = 1e-9;
    let mut worst = 0.0f64;
    let paths = [
        // the inner waypoints: at the first and last the path starts from and comes to rest
        (
            Path::Waypoints(w.clone()),
            w.times()[1..w.times().len() - 1].to_vec(),
        ),
        (Path::Samples(s.clone()), s.columns().0.to_vec()),
    ];
    for (p, knots) in &paths {
        for &k in knots {
            let (a, b) = (p.at(k - eps), p.at(k + eps));
            worst = worst
                .max((a.position - b.position).amax())
                .max((a.velocity - b.velocity).amax())
                .max((a.acceleration - b.acceleration).amax());
        }
    }
    for &k in s.columns().0 {
        let (a, b) = (psi.eval(k - eps), psi.eval(k + eps));
        worst = worst.max((a[2] - b[2]).abs()).max((a[1] - b[1]).abs());
    }
    // the jump over 2e-9 s is at most |jerk| 2e-9; measured 2.4e-10
    println!("largest jump across a joint: {worst:.1e}");
    assert!(worst < 3e-9, "{worst}");
    // an acceleration that steps by 1e-4 at a joint would be caught: the jerk does step there
    let (ja, jb) = (
        paths[0].0.at_with_jerk(w.times()[1] - eps).1,
        paths[0].0.at_with_jerk(w.times()[1] + eps).1,
    );
    assert!((ja - jb).amax() > 1e-4);
}

#[test]
fn waypoints_pass_the_points_at_rest_ends_within_the_limits() {
    let w = square_turn();
    let p = Path::Waypoints(w.clone());
    for (k, pt) in w.times().iter().zip(&w.points) {
        assert!((p.at(*k).position - pt).amax() < 1e-12);
    }
    assert_eq!(p.at(0.0).velocity, Vec2::zeros());
    assert!(p.at(w.duration()).velocity.amax() < 1e-15);
    assert_eq!(p.at(w.duration() + 5.0).position, *w.points.last().unwrap());
    let n = 200_000;
    let (mut v, mut a) = (0.0f64, 0.0f64);
    for i in 0..=n {
        let r = p.at(w.duration() * i as f64 / n as f64);
        v = v.max(r.velocity.norm());
        a = a.max(r.acceleration.norm());
    }
    // measured on this grid: a_max = 0.0499986 (limit 0.05, reached at a knot between grid
    // points), v_max = 0.0979 (limit 0.1)
    println!(
        "v_max {v} (limit {}), a_max {a} (limit {})",
        w.speed, w.accel
    );
    assert!(
        v <= w.speed * (1.0 + 1e-9) && a <= w.accel * (1.0 + 1e-9),
        "{v} {a}"
    );
    assert!(
        v > w.speed * 0.999 || a > w.accel * 0.999,
        "{v} {a}: no limit reached"
    );
}

#[test]
fn samples_interpolate_and_continue_straight() {
    let (s, _) = sampled();
    let p = Path::Samples(s.clone());
    let (t, x, y) = s.columns();
    for i in 0..t.len() {
        assert!((p.at(t[i]).position - Vec2::new(x[i], y[i])).amax() < 1e-12);
    }
    let end = *t.last().unwrap();
    let (a, b) = (p.at(end), p.at(end + 2.0));
    assert!((b.position - (a.position + a.velocity * 2.0)).amax() < 1e-12);
    assert!(a.acceleration.amax() < 1e-12);
}

#[test]
fn per_axis_phase_shifts_each_axis_and_equal_phases_match_one_phase() {
    let l = LineSine {
        amplitude: Vec2::new(0.1, 0.25),
        phase: Vec2::new(0.0, std::f64::consts::FRAC_PI_2),
        ..LineSine::paper()
    };
    let t = 1.3;
    let w = l.omega;
    let r = l.at(t);
    assert_eq!(r.position.x, 0.5 + 0.1 * t + 0.1 * (w * t).sin());
    assert!((r.position.y - 0.25 * (w * t).cos()).abs() < 1e-15);
    // the paper's reference written with one phase gives the same bits as before
    let p = LineSine::paper().at(t);
    assert_eq!(p.position.y, 0.25 * (w * t + 0.0).sin());
    assert_eq!(p.velocity.y, 0.0 + 0.25 * (w * (w * t).cos()));
}
