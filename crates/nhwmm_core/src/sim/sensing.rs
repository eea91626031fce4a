//! Realistic sensors and motors, plant-agnostic, in the one loop: between the plant's
//! `sensors(i)` and the controllers (noise, bias, a sample period with zero-order hold) and
//! between the controllers' torques and the plant (saturation at the motors' torque limits).
//!
//! Settings: [`SensorSettings`] (`[sensors]`) and [`MotorSettings`] (`[motors]`), both off by
//! default; off, a reading and a torque pass through bitwise and the run is the exact one. The
//! noise is Gaussian (Box-Muller on SplitMix64), one stream per agent seeded from
//! `sensors.seed` and the agent's index, drawn in a fixed order once per sample: a run is
//! repeatable whatever the thread count or the batch it runs in.

use super::settings::{MotorSettings, SensorSettings};
use crate::math::{wrap_angle, Nu};
use crate::signals::AgentSensors;

/// One agent's random stream: SplitMix64 (Steele, Lea and Flood, 2014) and Box-Muller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NoiseStream {
    state: u64,
}

const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

impl NoiseStream {
    /// The stream of agent `agent` for `seed`.
    pub fn new(seed: u64, agent: usize) -> Self {
        let mut s = NoiseStream {
            state: seed ^ (agent as u64).wrapping_add(1).wrapping_mul(GOLDEN_GAMMA),
        };
        s.next_u64();
        s
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GOLDEN_GAMMA);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform on (0, 1) (never 0: its logarithm is finite).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal (Box-Muller, the cosine branch).
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// The sensor and motor layer of a run: settings, one noise stream and one held reading per
/// agent (allocated once).
#[derive(Debug, Clone)]
pub struct Sensing {
    sensors: SensorSettings,
    motors: MotorSettings,
    /// The sample period in control periods.
    hold: usize,
    sensors_active: bool,
    streams: Vec<NoiseStream>,
    held: Vec<Option<AgentSensors>>,
}

impl Sensing {
    /// Exact sensors and unlimited motors for `n` agents.
    pub fn off(n: usize) -> Self {
        Sensing::new(SensorSettings::default(), MotorSettings::default(), 1.0, n)
    }

    /// The layer of `n` agents at the control period `dt` (settings validated by the caller).
    pub fn new(sensors: SensorSettings, motors: MotorSettings, dt: f64, n: usize) -> Self {
        Sensing {
            sensors,
            motors,
            hold: sensors.hold_steps(dt),
            sensors_active: sensors.is_active(),
            streams: (0..n).map(|i| NoiseStream::new(sensors.seed, i)).collect(),
            held: vec![None; n],
        }
    }

    /// Are the motors limited (the saturation recorded)?
    pub fn motors_active(&self) -> bool {
        self.motors.torque_limit.is_some()
    }

    /// What agent `i`'s controller reads at step `step` given the plant's exact reading: a new
    /// noisy, biased sample every `hold` steps, held in between.
    #[inline]
    pub fn read(&mut self, i: usize, step: usize, exact: AgentSensors) -> AgentSensors {
        if !self.sensors_active {
            return exact;
        }
        if step.is_multiple_of(self.hold) || self.held[i].is_none() {
            let s = self.sensors;
            let r = &mut self.streams[i];
            let mut m = exact;
            for k in 0..2 {
                m.own.wrist_force[k] += s.wrist_force_bias[k] + s.wrist_force_noise * r.normal();
            }
            for k in 3..7 {
                m.own.q[k] += s.encoder_bias + s.encoder_noise * r.normal();
            }
            m.grasp_angle =
                wrap_angle(m.grasp_angle + s.encoder_bias + s.encoder_noise * r.normal());
            for k in 0..4 {
                m.own.nu[k] += s.rate_noise * r.normal();
            }
            m.grasp_rate += s.rate_noise * r.normal();
            self.held[i] = Some(m);
        }
        self.held[i].unwrap_or(exact)
    }

    /// The torque the motors apply for the command `tau`, and in `saturated` 1 where a motor
    /// clipped it (0 elsewhere). Without limits `tau` itself, bitwise.
    #[inline]
    pub fn saturate(&self, tau: Nu, saturated: &mut Nu) -> Nu {
        match &self.motors.torque_limit {
            None => tau,
            Some(limit) => {
                let mut out = tau;
                for k in 0..4 {
                    let clipped = tau[k].clamp(-limit[k], limit[k]);
                    saturated[k] = if clipped != tau[k] { 1.0 } else { 0.0 };
                    out[k] = clipped;
                }
                out
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_streams_are_standard_normal_and_differ_by_agent() {
        let mut a = NoiseStream::new(7, 0);
        let n = 200_000;
        let x: Vec<f64> = (0..n).map(|_| a.normal()).collect();
        let mean = x.iter().sum::<f64>() / n as f64;
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
        // reached: |mean| 1e-3, |var - 1| 3e-3 (standard errors 2.2e-3, 3.2e-3)
        assert!(
            mean.abs() < 0.01 && (var - 1.0).abs() < 0.02,
            "{mean} {var}"
        );
        let (mut b, mut c) = (NoiseStream::new(7, 1), NoiseStream::new(7, 0));
        assert_ne!(NoiseStream::new(7, 0).next_u64(), b.next_u64());
        assert_eq!(NoiseStream::new(7, 0).next_u64(), c.next_u64());
    }

    #[test]
    fn saturation_clips_and_flags_only_what_exceeds() {
        let s = Sensing::new(
            SensorSettings::default(),
            MotorSettings {
                torque_limit: Some([1.0, 1.0, 2.0, 2.0]),
            },
            1e-3,
            1,
        );
        let mut flags = Nu::zeros();
        let out = s.saturate(Nu::new(0.5, -3.0, 2.0, 2.5), &mut flags);
        assert_eq!(out, Nu::new(0.5, -1.0, 2.0, 2.0));
        assert_eq!(flags, Nu::new(0.0, 1.0, 0.0, 1.0));
        let off = Sensing::off(1);
        let tau = Nu::new(1e9, -1e9, 0.1, 0.2);
        assert_eq!(off.saturate(tau, &mut flags), tau);
    }
}
