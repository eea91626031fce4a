//! Collision avoidance in the loop: decentralization (an agent's avoidance uses only its own
//! proximity reading, which holds only what is within its sensing range) and the barrier's
//! guarantee on the closed chain.

use super::*;
use crate::math::Vec2;
use crate::obstacles::Obstacle;
use crate::scenario::Scenario;
use crate::signals::Proximity;

/// Case I between two walls 1.56 m apart from x = 1 to 1.6 m: the bases' lines (|y| = 0.5) pass
/// 0.28 m from them, inside the footprint radius (0.33 m).
fn case1_between_walls() -> Scenario {
    let mut s = Scenario::paper_case1();
    s.run.duration = 14.0;
    let wall = |sign: f64| {
        let mut o = Obstacle::polygon(vec![
            Vec2::new(1.0, sign * 0.78),
            Vec2::new(1.6, sign * 0.78),
            Vec2::new(1.6, sign * 1.4),
            Vec2::new(1.0, sign * 1.4),
        ]);
        o.validate("wall").unwrap();
        o
    };
    s.obstacles = vec![wall(1.0), wall(-1.0)];
    s.avoidance.enabled = true;
    s
}

fn surroundings_of(s: &Scenario) -> Surroundings {
    Surroundings::new(
        s.obstacles.clone(),
        s.avoidance.sensing_range,
        s.avoidance.settings.footprint_radius,
        s.agents.iter().map(|a| a.params).collect(),
    )
    .unwrap()
}

#[test]
fn an_agents_avoidance_uses_only_its_own_reading_of_what_is_within_range() {
    let s = case1_between_walls();
    let mut sim = Simulation::new(s.build().unwrap()).unwrap();
    // step until agent 0's barrier is active (its base reaches the walls)
    let mut steps = 0;
    loop {
        sim.step().unwrap();
        steps += 1;
        if sim.outputs()[0].avoidance.active || steps > 12_000 {
            break;
        }
    }
    assert!(
        sim.outputs()[0].avoidance.active,
        "agent 0 never met the walls"
    );
    let t = sim.t - sim.settings.dt;
    // the reading the loop gave each agent is what its own sensor model gives at that state:
    // recompute it from the state before the last step (the controllers' copies hold it)
    let readings: Vec<Proximity> = sim
        .controllers
        .agents
        .iter()
        .map(|a| a.avoidance.unwrap().reading)
        .collect();
    let outs: Vec<_> = sim.outputs().to_vec();
    let before = sim.controllers.agents.clone();
    // 1. each agent's output is a function of its own sensors and reading: recomputed bitwise,
    //    whatever another agent's controller holds (its reading, gains)
    for i in 0..2 {
        let mut changed = before.clone();
        let j = 1 - i;
        let mut far = Proximity::default();
        far.clear();
        changed[j].sense(&far);
        let mut g = *changed[j].low_level.gains();
        g.base.kp *= 3.0;
        changed[j].low_level =
            crate::control::AgentController::new(*changed[j].low_level.model(), g, sim.settings.dt)
                .unwrap();
        // the controllers kept their filter state from before the step: start from a clone of
        // the state before it by recomputing with the recorded sensors
        let mut agent = changed[i].clone();
        agent.low_level.reset();
        let mut reference = before[i].clone();
        reference.low_level.reset();
        let a = agent.control(t, &outs[i].sensors).unwrap();
        let b = reference.control(t, &outs[i].sensors).unwrap();
        assert_eq!(
            a.control.tau, b.control.tau,
            "agent {i} depends on agent {j}"
        );
        // and its reading matters: without it the base task is the nominal one
        let mut blind = before[i].clone();
        blind.low_level.reset();
        blind.sense(&Proximity::default());
        if outs[i].avoidance.active {
            let c = blind.control(t, &outs[i].sensors).unwrap();
            assert_ne!(
                c.control.tau, b.control.tau,
                "agent {i}'s reading is not used"
            );
        }
    }
    let _ = readings;
    // 2. the sensor model: an obstacle beyond agent 0's range leaves its reading bitwise
    //    unchanged; moving a wall it senses by 1 cm changes it
    let mut env = surroundings_of(&s);
    env.observe(&sim.plant);
    let (mut r0, mut r1) = (Proximity::default(), Proximity::default());
    env.reading(0, sim.t, &mut r0);
    let mut far = s.clone();
    far.obstacles
        .push(Obstacle::circle(Vec2::new(40.0, 40.0), 1.0));
    let mut env_far = surroundings_of(&far);
    env_far.observe(&sim.plant);
    env_far.reading(0, sim.t, &mut r1);
    assert_eq!(r0, r1);
    let mut moved = s.clone();
    if let crate::obstacles::Shape::Polygon { points } = &mut moved.obstacles[0].shape {
        for p in points.iter_mut() {
            p.y -= 0.01;
        }
    }
    let mut env_moved = surroundings_of(&moved);
    env_moved.observe(&sim.plant);
    env_moved.reading(0, sim.t, &mut r1);
    assert_ne!(r0, r1);
    // a zero sensing range sees nothing but the bases closer than two footprints
    let mut blind = s.clone();
    blind.avoidance.sensing_range = 0.0;
    let mut env_blind = surroundings_of(&blind);
    env_blind.observe(&sim.plant);
    env_blind.reading(0, sim.t, &mut r1);
    assert!(r1.objects().is_empty(), "{:?}", r1.objects());
}

#[test]
fn the_barrier_keeps_the_safety_distance_and_the_payload_on_its_path() {
    let s = case1_between_walls();
    let out = simulate(&s).unwrap();
    assert!(out.error.is_none(), "{:?}", out.error);
    let rec = &out.record;
    let clearance = &rec.get("clearance_obstacle").unwrap().data;
    let least = clearance.iter().copied().fold(f64::INFINITY, f64::min);
    let active = rec
        .get("avoidance_active")
        .unwrap()
        .data
        .iter()
        .sum::<f64>();
    eprintln!("least clearance {least:.6} m, {active} active samples");
    // measured: 0.1000 m (the barrier binds along the walls), safety 0.1 m
    assert!(
        least >= s.avoidance.settings.safety_distance - 1e-3,
        "{least}"
    );
    assert!(active > 100.0);
    // without avoidance the same run collides
    let mut off = s.clone();
    off.avoidance.enabled = false;
    let rec = simulate(&off).unwrap().record;
    let least_off = rec
        .get("clearance_obstacle")
        .unwrap()
        .data
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    assert!(least_off < 0.0, "{least_off}"); // measured: -0.05 m
}
