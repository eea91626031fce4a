use nhwmm_core::scenario::Scenario;
use nhwmm_core::sim::{simulate, simulate_single, SingleScenario};

fn show(name: &str, o: &nhwmm_core::sim::Outcome, n: usize) {
    let r = &o.record;
    let t = &r.get("t").unwrap().data;
    println!(
        "{name}: steps {} err {:?} samples {}",
        o.steps,
        o.error,
        t.len()
    );
    let ee = &r.get("ee").unwrap().data;
    let eed = &r.get("ee_desired").unwrap().data;
    let b = &r.get("base").unwrap().data;
    let bd = &r.get("base_desired").unwrap().data;
    for &ts in &[0.0, 0.5, 1.0, 2.0, 4.0, 10.0, 20.0] {
        let k = t.iter().position(|x| (x - ts).abs() < 1e-9);
        let Some(k) = k else { continue };
        let mut s = format!("t={ts:5.1}");
        for i in 0..n {
            let o = (k * n + i) * 2;
            let e = ((ee[o] - eed[o]).powi(2) + (ee[o + 1] - eed[o + 1]).powi(2)).sqrt();
            let eb = ((b[o] - bd[o]).powi(2) + (b[o + 1] - bd[o + 1]).powi(2)).sqrt();
            s += &format!(" | ee{i} {e:.2e} base{i} {eb:.2e}");
        }
        if let Some(pp) = r.get("payload_pose") {
            let pd = &r.get("payload_pose_desired").unwrap().data;
            let p = &pp.data;
            let e =
                ((p[3 * k] - pd[3 * k]).powi(2) + (p[3 * k + 1] - pd[3 * k + 1]).powi(2)).sqrt();
            let fi = &r.get("internal_force").unwrap();
            let m = fi.width();
            s += &format!(
                " | payload {e:.2e} psi {:.2e} int {:.3} res {:.1e}",
                p[3 * k + 2],
                fi.data[k * m],
                r.get("closure_residual").unwrap().data[k * n]
            );
        }
        println!("{s}");
    }
}

fn main() {
    let o = simulate_single(&SingleScenario::default()).unwrap();
    show("single", &o, 1);
    let mut s = SingleScenario::default();
    s.gains.null_space = nhwmm_core::control::NullSpaceMode::Paper;
    show("single-paper", &simulate_single(&s).unwrap(), 1);
    let t0 = std::time::Instant::now();
    let o = simulate(&Scenario::paper_case1()).unwrap();
    println!("case1 wall {:?}", t0.elapsed());
    show("case1", &o, 2);
    show("case2", &simulate(&Scenario::paper_case2()).unwrap(), 2);
}
