//! The generic loop with a toy plant: the order of the plant's calls, what the record holds at
//! which time, and how divergence and closure violations stop a run.

use super::controllers::{Controllers, SingleOutput};
use super::settings::RunSettings;
use super::simulation::Simulation;
use crate::control::{ControlOutput, Sensors, SharedPlan};
use crate::error::{Error, Result};
use crate::math::{Nu, Vec2};
use crate::plant::{AgentSensors, AgentTruth, PayloadTruth, Plant, PlantView, StateLayout};

/// One agent whose `q[0]` is a unit mass pushed by `tau[0]` (`q0'' = tau0`, integrated exactly
/// over each period with the torque held); logs every call.
struct Toy {
    x: [f64; 11],
    calls: Vec<&'static str>,
    /// `closure_violation` reports agent 0 from this time on.
    closure_fails_at: f64,
    t_begin: f64,
}

impl Toy {
    fn new() -> Self {
        Toy {
            x: [0.0; 11],
            calls: Vec::new(),
            closure_fails_at: f64::INFINITY,
            t_begin: 0.0,
        }
    }
}

impl PlantView for Toy {
    fn layout(&self) -> StateLayout {
        StateLayout::single()
    }

    fn state(&self) -> &[f64] {
        &self.x
    }

    fn sensors(&self, _i: usize) -> AgentSensors {
        let l = self.layout();
        AgentSensors {
            own: Sensors {
                q: l.q(&self.x, 0),
                nu: l.nu(&self.x, 0),
                wrist_force: Vec2::zeros(),
            },
            grasp_angle: 0.0,
            grasp_rate: 0.0,
        }
    }

    fn closure_violation(&self, _limit: f64) -> Option<usize> {
        (self.t_begin >= self.closure_fails_at).then_some(0)
    }

    fn truth(&self, _i: usize) -> AgentTruth {
        let l = self.layout();
        AgentTruth {
            q: l.q(&self.x, 0),
            nu: l.nu(&self.x, 0),
            ..Default::default()
        }
    }

    fn arm_joints(&self, _i: usize) -> (Vec2, Vec2) {
        (Vec2::zeros(), Vec2::zeros())
    }

    fn payload(&self) -> Option<PayloadTruth> {
        None
    }

    fn grasp_forces(&self) -> &[Vec2] {
        &[]
    }

    fn kinetic_energy(&self) -> f64 {
        0.5 * self.x[7] * self.x[7]
    }
}

impl Plant for Toy {
    fn begin(&mut self, t: f64, _dt: f64, _tau: &[Nu]) -> Result<()> {
        self.calls.push("begin");
        self.t_begin = t;
        Ok(())
    }

    fn advance(&mut self, _t: f64, dt: f64, tau: &[Nu]) -> Result<()> {
        self.calls.push("advance");
        let a = tau[0][0];
        self.x[0] += self.x[7] * dt + 0.5 * a * dt * dt;
        self.x[7] += a * dt;
        Ok(())
    }

    fn sample_sensors(&mut self, _tau: &[Nu]) -> Result<()> {
        self.calls.push("sample");
        Ok(())
    }
}

/// A constant push `tau[0]`.
struct Push(f64);

impl Controllers for Push {
    type Output = SingleOutput;
    fn len(&self) -> usize {
        1
    }
    fn control(&mut self, _i: usize, _t: f64, _s: &AgentSensors) -> Result<SingleOutput> {
        Ok(SingleOutput {
            control: ControlOutput {
                tau: Nu::new(self.0, 0.0, 0.0, 0.0),
                ..Default::default()
            },
            command: Default::default(),
        })
    }
    fn plan(&self) -> Option<&SharedPlan> {
        None
    }
}

fn settings(duration: f64, every: usize) -> RunSettings {
    RunSettings {
        dt: 0.1,
        duration,
        record_every: every,
        ..Default::default()
    }
}

#[test]
fn the_loop_calls_the_plant_in_order_and_records_each_period_start() {
    let mut sim = Simulation::from_parts(Toy::new(), Push(1.0), settings(1.0, 3)).unwrap();
    for _ in 0..2 {
        sim.step().unwrap();
    }
    assert_eq!(
        sim.plant.calls,
        ["begin", "advance", "sample", "begin", "advance", "sample"]
    );
    let o = Simulation::from_parts(Toy::new(), Push(1.0), settings(1.0, 3))
        .unwrap()
        .run()
        .unwrap();
    assert!(o.error.is_none(), "{:?}", o.error);
    assert_eq!(o.steps, 10);
    let t = &o.record.get("t").unwrap().data;
    let q = o.record.get("q").unwrap();
    assert_eq!(q.shape, [7]); // one agent: no agent axis
                              // every 3rd period start and the last: t_k with x_k, the exact 1/2 t^2 of a unit push
    assert_eq!(t.len(), 5);
    for (k, tk) in t.iter().enumerate() {
        let want = [0.0, 0.3, 0.6, 0.9, 1.0][k];
        assert!((tk - want).abs() < 1e-12, "t[{k}] = {tk}");
        let q0 = q.data[7 * k];
        assert!((q0 - 0.5 * want * want).abs() < 1e-12, "q0 at {want}: {q0}");
    }
    let e = &o.record.get("kinetic_energy").unwrap().data;
    assert!((e[4] - 0.5).abs() < 1e-12, "energy at t = 1: {}", e[4]);
}

#[test]
fn a_state_past_the_divergence_limit_stops_the_run_naming_the_entry() {
    let mut s = settings(10.0, 1);
    s.divergence_limit = 3.0; // q0 = t^2 / 2 passes 3 at t = 2.45 (step 25; nu0 = 2.5)
    let o = Simulation::from_parts(Toy::new(), Push(1.0), s)
        .unwrap()
        .run()
        .unwrap();
    match o.error {
        Some(Error::Diverged {
            step,
            ref quantity,
            agent,
            ..
        }) => {
            assert_eq!((step, quantity.as_str(), agent), (25, "q[0]", Some(0)));
        }
        ref e => panic!("expected a divergence, got {e:?}"),
    }
    assert_eq!(
        o.record.len(),
        25,
        "every period start before the divergence"
    );
}

#[test]
fn a_closure_violation_stops_before_recording_its_state() {
    let mut toy = Toy::new();
    toy.closure_fails_at = 0.45;
    let o = Simulation::from_parts(toy, Push(1.0), settings(1.0, 1))
        .unwrap()
        .run()
        .unwrap();
    assert!(
        matches!(o.error, Some(Error::Diverged { step: 5, ref quantity, agent: Some(0), .. })
            if quantity == "closure_residual"),
        "{:?}",
        o.error
    );
    assert_eq!(o.record.len(), 5, "t = 0 .. 0.4 recorded, not 0.5");
}

#[test]
fn controllers_must_match_the_plants_agents() {
    struct Two;
    impl Controllers for Two {
        type Output = SingleOutput;
        fn len(&self) -> usize {
            2
        }
        fn control(&mut self, i: usize, t: f64, s: &AgentSensors) -> Result<SingleOutput> {
            Push(0.0).control(i, t, s)
        }
        fn plan(&self) -> Option<&SharedPlan> {
            None
        }
    }
    let e = Simulation::from_parts(Toy::new(), Two, settings(1.0, 1))
        .err()
        .unwrap();
    assert!(e.to_string().contains("controllers"), "{e}");
}

#[test]
fn the_single_agent_scenario_reads_the_shared_run_settings() {
    use crate::config::Value;
    use crate::sim::{simulate_single, SingleScenario};
    // the base's centre starts 5 cm plus the look-ahead distance behind x = 0: |q[0]| > 1e-3 m
    // already, so the first state check (after step 1) stops the run
    let v = Value::table()
        .with("duration", 1.0)
        .with("divergence_limit", 1e-3);
    let s = SingleScenario::from_value(&v).unwrap();
    assert_eq!((s.run.duration, s.run.divergence_limit), (1.0, 1e-3));
    let o = simulate_single(&s).unwrap();
    assert!(
        matches!(
            o.error,
            Some(Error::Diverged {
                step: 1,
                agent: Some(0),
                ..
            })
        ),
        "{:?}",
        o.error
    );
    let bad = Value::table().with("closure_limit", 1e-3);
    let m = SingleScenario::from_value(&bad).unwrap_err().to_string();
    assert!(
        m.contains("closure_limit") && m.contains("unknown key"),
        "{m}"
    );
}
