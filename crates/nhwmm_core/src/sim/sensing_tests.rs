//! Realistic sensors and motors in closed loop (sim::sensing): off by default (the golden
//! hashes cover that), seeded noise repeatable and independent of batching, the zero-order hold,
//! and saturation recorded.

use crate::record::Record;
use crate::scenario::Scenario;
use crate::sim::{simulate, simulate_many};

fn run(s: &Scenario) -> Record {
    let o = simulate(s).expect("runs");
    assert!(o.error.is_none(), "{:?}", o.error);
    o.record
}

fn data<'a>(r: &'a Record, name: &str) -> &'a [f64] {
    &r.get(name).expect(name).data
}

fn rms_after(r: &Record, t0: f64) -> f64 {
    let (t, p, d) = (
        data(r, "t"),
        data(r, "payload_pose"),
        data(r, "payload_pose_desired"),
    );
    let (mut s, mut n) = (0.0, 0.0);
    for k in (0..t.len()).filter(|&k| t[k] >= t0) {
        s += (p[3 * k] - d[3 * k]).powi(2) + (p[3 * k + 1] - d[3 * k + 1]).powi(2);
        n += 1.0;
    }
    (s / n).sqrt()
}

fn noisy(seed: u64) -> Scenario {
    let mut s = Scenario::paper_case1();
    s.run.duration = 6.0;
    s.sensors.wrist_force_noise = 0.2;
    s.sensors.encoder_noise = 1e-5;
    s.sensors.rate_noise = 1e-4;
    s.sensors.seed = seed;
    s
}

#[test]
fn seeded_noise_is_repeatable_independent_of_the_batch_and_degrades_tracking_gracefully() {
    let a = run(&noisy(3));
    let b = run(&noisy(3));
    assert_eq!(data(&a, "q"), data(&b, "q"));
    // in a batch, side by side in the lanes: bitwise the run alone on the batch's kernel
    let batch = simulate_many(&[noisy(4), noisy(3)]).unwrap();
    let from_batch = batch[1].as_ref().unwrap();
    let mut alone = noisy(3);
    alone.run.kernel = from_batch.kernel.unwrap().into();
    let alone = run(&alone);
    let from_batch = &from_batch.record;
    assert_eq!(data(&alone, "q"), data(from_batch, "q"));
    assert_eq!(data(&alone, "tau"), data(from_batch, "tau"));
    let c = run(&noisy(4));
    assert_ne!(data(&a, "q"), data(&c, "q"));
    // what the agents read is noisy: the raw wrist reading minus the truth has the set spread
    let (raw, truth) = (data(&a, "wrist_force_raw"), data(&a, "grasp_force"));
    let n = raw.len();
    let d: Vec<f64> = raw.iter().zip(truth).map(|(r, t)| r - t).collect();
    let sd = (d.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
    println!("wrist reading minus grasp force: RMS {sd:.4} N (noise 0.2 N)");
    // reached: 0.232 N; the reading is F(x_k, tau_{k-1}), the recorded truth F(x_k, tau_k)
    assert!((sd - 0.2).abs() < 0.05, "wrist noise spread {sd}");
    let clean = {
        let mut s = Scenario::paper_case1();
        s.run.duration = 6.0;
        run(&s)
    };
    let (e_noisy, e_clean) = (rms_after(&a, 4.0), rms_after(&clean, 4.0));
    println!("payload RMS after 4 s: exact sensors {e_clean:e} m, noisy {e_noisy:e} m");
    // reached: 2.8e-6 m exact, 2.4e-5 m noisy: bounded, far below the 7 cm initial error
    assert!(e_noisy > e_clean && e_noisy < 1e-3, "{e_noisy}");
}

#[test]
fn a_sample_period_holds_the_readings() {
    let mut s = Scenario::paper_case1();
    s.run.duration = 0.5;
    s.sensors.sample_period = 5.0 * s.run.dt;
    let r = run(&s);
    let raw = data(&r, "wrist_force_raw");
    let (n, w) = (data(&r, "t").len(), 4); // 2 agents x 2 components per sample
    for k in 1..n {
        let same = raw[k * w..(k + 1) * w] == raw[(k - 1) * w..k * w];
        assert_eq!(same, k % 5 != 0, "sample {k}");
    }
    let mut bad = Scenario::paper_case1();
    bad.sensors.sample_period = 2.5e-3;
    match bad.validate() {
        Err(crate::Error::InvalidParameter { name, .. }) => {
            assert_eq!(name, "sensors.sample_period")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn torque_limits_saturate_and_are_recorded() {
    let mut s = Scenario::paper_case1();
    s.run.duration = 4.0;
    let free = run(&s);
    let peak = data(&free, "tau")
        .iter()
        .fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(free.get("saturated").is_none(), "recorded only with limits");
    let limit = 0.5 * peak;
    s.motors.torque_limit = Some([limit; 4]);
    let r = run(&s);
    let (tau, cmd, sat) = (
        data(&r, "tau"),
        data(&r, "tau_commanded"),
        data(&r, "saturated"),
    );
    assert_eq!(r.get("saturated").unwrap().shape, vec![2, 4]);
    let mut clipped = 0;
    for ((t, c), f) in tau.iter().zip(cmd).zip(sat) {
        assert_eq!(*t, c.clamp(-limit, limit));
        assert_eq!(*f == 1.0, c.abs() > limit);
        clipped += (*f == 1.0) as usize;
    }
    println!(
        "peak |tau| {peak:.2} N m; limit {limit:.2}: {clipped} of {} torques clipped",
        sat.len()
    );
    assert!(clipped > 0);
}
