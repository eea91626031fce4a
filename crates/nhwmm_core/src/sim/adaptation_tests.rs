//! The adaptive payload estimate in closed loop (control::payload_estimation): case II with
//! adaptation reaches the true mass and case I's tracking, a heading reference makes the yaw
//! inertia converge, a reference without acceleration leaves the estimates (and case II's
//! tracking) alone, and the agents' decentralized estimates agree.

use crate::control::AdaptationLaw;
use crate::math::{Vec2, Vec3};
use crate::record::Record;
use crate::scenario::Scenario;
use crate::sim::simulate;
use crate::trajectory::{CubicSpline, EndCondition, Heading, Path};

fn run(s: &Scenario) -> Record {
    let o = simulate(s).expect("runs");
    assert!(o.error.is_none(), "{}: {:?}", s.name, o.error);
    o.record
}

fn signal<'a>(rec: &'a Record, name: &str) -> &'a [f64] {
    &rec.get(name).expect(name).data
}

/// RMS of the payload position error over `[t0, t1]`, m.
fn rms_error(rec: &Record, t0: f64, t1: f64) -> f64 {
    let (t, p, d) = (
        signal(rec, "t"),
        signal(rec, "payload_pose"),
        signal(rec, "payload_pose_desired"),
    );
    let (mut sum, mut n) = (0.0, 0.0);
    for k in (0..t.len()).filter(|&k| t[k] >= t0 && t[k] <= t1) {
        sum += (p[3 * k] - d[3 * k]).powi(2) + (p[3 * k + 1] - d[3 * k + 1]).powi(2);
        n += 1.0;
    }
    (sum / n).sqrt()
}

/// Agent 0's estimate (mass, inertia) at the first sample at or after `tc`.
fn estimate_at(rec: &Record, tc: f64) -> (f64, f64) {
    let t = signal(rec, "t");
    let k = t.iter().position(|x| *x >= tc - 1e-9).expect("sampled");
    let n = rec.get("payload_mass_estimate").unwrap().shape[0];
    (
        signal(rec, "payload_mass_estimate")[n * k],
        signal(rec, "payload_inertia_estimate")[n * k],
    )
}

/// The largest difference between two agents' estimates over the run.
fn disagreement(rec: &Record, name: &str) -> f64 {
    let x = signal(rec, name);
    x.chunks(2).map(|c| (c[0] - c[1]).abs()).fold(0.0, f64::max)
}

#[test]
fn case2_adaptive_finds_the_mass_and_tracks_like_case1() {
    let a = run(&Scenario::paper_case2_adaptive());
    let (m10, _) = estimate_at(&a, 10.0);
    // reached: 2.0071 kg (0.36 %)
    assert!(
        (m10 - 2.0).abs() <= 0.02 * 2.0,
        "mass estimate at 10 s: {m10}"
    );
    let c1 = run(&Scenario::paper_case1());
    let (ea, e1) = (rms_error(&a, 10.0, 20.0), rms_error(&c1, 10.0, 20.0));
    // reached: 2.81e-6 m against case I's 2.61e-6 m (1.08x); case II: 1.39e-4 m
    assert!(
        ea <= 1.5 * e1,
        "RMS 10-20 s: adaptive {ea:e}, case I {e1:e}"
    );
    // each agent adapts from its own payload estimate: reached 1.4e-10 kg, 0 kg m^2
    let d = disagreement(&a, "payload_mass_estimate");
    println!("case II adaptive: m^ {m10:.4} kg at 10 s; RMS 10-20 s {ea:.2e} m (case I {e1:.2e} m); agents differ by at most {d:.1e} kg");
    assert!(d < 1e-9, "agents' mass estimates differ by {d:e}");
    assert!(disagreement(&a, "payload_inertia_estimate") < 1e-9);
    // the shape is (T, N) and the fixed estimate is constant in case II
    let c2 = run(&Scenario::paper_case2());
    assert_eq!(c2.get("payload_mass_estimate").unwrap().shape, vec![2]);
    assert!(signal(&c2, "payload_mass_estimate")
        .iter()
        .all(|m| *m == 1.5));
}

/// Case II adaptive with the heading `0.3 sin(0.4 pi t)` rad and the inertia believed 40 % low.
fn heading_excited() -> Scenario {
    let mut s = Scenario::paper_case2_adaptive();
    let ts: Vec<f64> = (0..=220).map(|k| k as f64 * 0.1).collect();
    let psi: Vec<f64> = ts
        .iter()
        .map(|t| 0.3 * (0.4 * std::f64::consts::PI * t).sin())
        .collect();
    s.reference.heading = Heading::Sampled(CubicSpline::new(&ts, &psi, EndCondition::Natural));
    s.payload_estimate.inertia *= 0.6;
    s
}

#[test]
fn a_sinusoidal_heading_makes_the_inertia_estimate_converge() {
    let s = heading_excited();
    let truth = s.payload.inertia;
    let rec = run(&s);
    let (m, i) = estimate_at(&rec, 15.0);
    println!("heading excited: m^ {m:.4} kg, I^ {i:.5} kg m^2 (truth {truth:.5}) at 15 s");
    // reached: m 2.0072 kg; I 0.0304 kg m^2 against 0.0267 (+14 %, from -40 %): the bias of
    // the low-level force tracking (next test), not noise
    assert!((m - 2.0).abs() <= 0.02 * 2.0, "mass {m}");
    assert!((i - truth).abs() <= 0.2 * truth, "inertia {i} vs {truth}");
    // without heading excitation the inertia estimate stays where it started
    let flat = run(&Scenario::paper_case2_adaptive());
    let (_, i0) = estimate_at(&flat, 15.0);
    assert!((i0 - truth).abs() < 1e-3 * truth, "{i0}");
}

#[test]
fn the_inertia_estimates_bias_is_the_force_loops_tracking_error() {
    // the law assumes the agents exert the commanded F_o; the wrist filter (T_f) and the force
    // gain k_f of eq. (15) set how far they do. A faster filter or a softer k_f shrinks the bias
    let truth = heading_excited().payload.inertia;
    let bias = |f: &dyn Fn(&mut Scenario)| {
        let mut s = heading_excited();
        f(&mut s);
        let (m, i) = estimate_at(&run(&s), 15.0);
        println!(
            "T_f {} s, k_f {}: m^ {m:.4} kg, I^ {i:.5} kg m^2 ({:+.1} %)",
            s.agent_gains.force_filter_time,
            s.agent_gains.ee.kf,
            100.0 * (i / truth - 1.0)
        );
        (i / truth - 1.0).abs()
    };
    let default = bias(&|_| {});
    let fast_filter = bias(&|s| s.agent_gains.force_filter_time = 0.002);
    let soft_kf = bias(&|s| s.agent_gains.ee.kf = 0.1);
    // reached: 14.0 %, 3.8 %, 3.5 %
    assert!(fast_filter < 0.5 * default && soft_kf < 0.5 * default);
    assert!(fast_filter < 0.1 && soft_kf < 0.1);
}

#[test]
fn a_reference_without_acceleration_leaves_the_estimates_bounded_and_tracking_as_case2() {
    let still = |mut s: Scenario| {
        if let Path::LineSine(l) = &mut s.reference.position {
            l.amplitude = Vec2::zeros();
        }
        s.initial_payload_offset = Vec3::zeros();
        for a in s.agents.iter_mut() {
            a.initial_base_offset = Vec2::zeros();
        }
        s
    };
    let a = run(&still(Scenario::paper_case2_adaptive()));
    let c2 = run(&still(Scenario::paper_case2()));
    let m = signal(&a, "payload_mass_estimate");
    let bounds = Scenario::paper_case2_adaptive().adaptation.mass_bounds;
    assert!(m.iter().all(|x| (bounds[0]..=bounds[1]).contains(x)));
    let (ea, e2) = (rms_error(&a, 4.0, 20.0), rms_error(&c2, 4.0, 20.0));
    // reached: 4.8e-12 m both, equal to 2e-9 relative (F_o = Y(xdd_r) theta^ + K_D s is eq. 8
    // up to rounding): the desired acceleration is zero, nothing adapts
    assert!(ea <= e2 * (1.0 + 1e-6), "adaptive {ea:e}, case II {e2:e}");
    assert!(m.iter().all(|x| *x == 1.5));
    // the Slotine-Li regressor (xdd_r) adapts on the start-up transient instead: its mass
    // estimate leaves for 19.4 kg and its error is larger than case II's (1.4e-5 m vs 4.8e-12)
    let mut sl = still(Scenario::paper_case2_adaptive());
    sl.adaptation.law = AdaptationLaw::SlotineLi;
    let b = run(&sl);
    println!(
        "no acceleration: desired compensation m^ {:.4} kg, RMS after 4 s {ea:.2e} m (case II \
         {e2:.2e} m); slotine_li m^ {:.4} kg at 10 s, RMS {:.2e} m",
        estimate_at(&a, 10.0).0,
        estimate_at(&b, 10.0).0,
        rms_error(&b, 4.0, 20.0)
    );
    assert!(estimate_at(&b, 10.0).0 > 10.0);
    assert!(rms_error(&b, 4.0, 20.0) > 1e3 * e2);
    // on the paper's reference the Slotine-Li regressor finds the mass too (2.0071 kg at 10 s)
    let mut paper = Scenario::paper_case2_adaptive();
    paper.adaptation.law = AdaptationLaw::SlotineLi;
    let p = run(&paper);
    println!(
        "paper reference, slotine_li: m^ {:.4} kg at 10 s, RMS 10-20 s {:.2e} m",
        estimate_at(&p, 10.0).0,
        rms_error(&p, 10.0, 20.0)
    );
    assert!((estimate_at(&p, 10.0).0 - 2.0).abs() < 0.04);
}
