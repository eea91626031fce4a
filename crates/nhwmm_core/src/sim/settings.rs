//! The settings of one run, whatever its plant: the control period, the length, what is
//! recorded and when a run counts as diverged. Read from the scenario's root keys of the same
//! names by [`RunSettings::read`], checked once by [`RunSettings::validate`].

use crate::config::{TableReader, Value};
use crate::error::{float, Error, Result};
use crate::lanes::KernelChoice;

use crate::parallel::MAX_THREADS;

/// The most steps a run may take.
pub const MAX_STEPS: f64 = 1e10;

/// How one run goes. Every field is a root key of a scenario (TOML file or Python dict).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSettings {
    /// `dt`: the control period, s; the plant advances over it with the torques held (the
    /// analytic plants take one RK4 step of `dt`, the controllers' force filters sample at it).
    /// Positive and finite. Default 1e-3.
    pub dt: f64,
    /// `duration`: simulated time, s; the run takes `round(duration / dt)` steps, at least 1 and
    /// at most 1e10. Default 20.
    pub duration: f64,
    /// `record_every`: record every k-th step (the first and the last step are always
    /// recorded). At least 1. Default 1.
    pub record_every: usize,
    /// `divergence_limit`: a state entry whose magnitude exceeds this (or is not finite) stops the
    /// run as diverged. Positive. Default 1e6.
    pub divergence_limit: f64,
    /// `closure_limit`: a loop-closure residual `|ee_i - (x_o + R rho_i)|` above this, m, stops
    /// the run as diverged (plants without a closed chain have no residual; the single-agent
    /// scenario does not read the key). Positive. Default 1e-3.
    pub closure_limit: f64,
    /// `record_limit`: the largest record the run may reserve, bytes, at least 1 (default
    /// `None`: the limit of [`crate::memory`], env `NHWMM_RECORD_LIMIT`).
    pub record_limit: Option<u64>,
    /// `kernel`: the build of the per-agent kernels of the closed-chain plant and of the
    /// agents' controllers, `"auto" | "scalar" | "sse2" | "avx2"` ([`KernelChoice`]):
    /// `"scalar"` is the reference path (one agent at a time), the others run four agents per
    /// SIMD lane vector; `"auto"` takes AVX2 where the CPU has it (else SSE2) from 3 agents on
    /// and the scalar path for 2 (a chunk of four has two idle lanes there:
    /// [`crate::lanes::AUTO_MIN_AGENTS`]). The runs without the closed chain's kernels (the
    /// single agent, rapier) ignore it. Default `"auto"`.
    pub kernel: KernelChoice,
    /// `threads`: threads the closed-chain plant and the agents' controllers split the agents over
    /// within each step (1: the calling thread only), from 1 to 1024. Results do not depend on it. Default 1.
    pub threads: usize,
}

impl Default for RunSettings {
    fn default() -> Self {
        RunSettings {
            dt: 1e-3,
            duration: 20.0,
            record_every: 1,
            divergence_limit: 1e6,
            closure_limit: 1e-3,
            record_limit: None,
            kernel: KernelChoice::Auto,
            threads: 1,
        }
    }
}

/// Which keys a scenario kind reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SettingsKeys {
    /// All of them (the collective).
    All,
    /// All but `closure_limit` (a plant without a closed chain).
    NoClosure,
}

impl RunSettings {
    /// Number of control periods of the run.
    pub fn steps(&self) -> usize {
        (self.duration / self.dt).round() as usize
    }

    /// Samples a full record holds: every `record_every`-th step, the last, and a spare.
    pub fn record_capacity(&self) -> usize {
        self.steps() / self.record_every.max(1) + 2
    }

    /// The record limit of this run: `record_limit`, or the default of [`crate::memory`].
    pub fn record_limit_or_default(&self) -> Result<u64> {
        match self.record_limit {
            Some(l) => Ok(l),
            None => crate::memory::default_record_limit(),
        }
    }

    /// Checks every field, naming the key that is wrong.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("dt", self.dt),
            ("duration", self.duration),
            ("divergence_limit", self.divergence_limit),
            ("closure_limit", self.closure_limit),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    value: v,
                    requirement: "positive and finite",
                });
            }
        }
        if self.duration / self.dt > MAX_STEPS {
            return Err(Error::InvalidParameter {
                name: "duration".into(),
                value: self.duration,
                requirement: "at most 1e10 steps of dt",
            });
        }
        if self.steps() == 0 {
            return Err(Error::Config {
                key: "duration".into(),
                message: format!(
                    "`duration` = {} s is less than half of `dt` = {} s: the run would take 0 steps",
                    float(self.duration),
                    float(self.dt)
                ),
            });
        }
        if self.record_every == 0 {
            return Err(Error::InvalidParameter {
                name: "record_every".into(),
                value: 0.0,
                requirement: "at least 1",
            });
        }
        if self.record_limit == Some(0) {
            return Err(Error::InvalidParameter {
                name: "record_limit".into(),
                value: 0.0,
                requirement: "an integer number of bytes from 1 to 1.8e19",
            });
        }
        if !(1..=MAX_THREADS).contains(&self.threads) {
            return Err(Error::InvalidParameter {
                name: "threads".into(),
                value: self.threads as f64,
                requirement: "from 1 to 1024",
            });
        }
        Ok(())
    }

    /// Reads the settings' keys of a scenario's root table over `base` (what is absent keeps
    /// `base`'s value); does not validate (the scenario validates once it is complete).
    pub fn read(r: &mut TableReader<'_>, base: RunSettings, keys: SettingsKeys) -> Result<Self> {
        let mut s = base;
        s.dt = r.f64_or("dt", s.dt)?;
        s.duration = r.f64_or("duration", s.duration)?;
        s.record_every = r.usize_or("record_every", s.record_every, "a positive integer")?;
        s.divergence_limit = r.f64_or("divergence_limit", s.divergence_limit)?;
        if keys == SettingsKeys::All {
            s.closure_limit = r.f64_or("closure_limit", s.closure_limit)?;
        }
        if r.has("kernel") {
            let name = r.text_or("kernel", "auto")?;
            s.kernel = KernelChoice::parse(&name).ok_or_else(|| Error::Config {
                key: r.path("kernel"),
                message: format!(
                    "unknown kernel `{name}`; known: {}",
                    KernelChoice::NAMES.join(", ")
                ),
            })?;
        }
        s.threads = r.usize_or("threads", s.threads, "an integer from 1 to 1024")?;
        s.record_limit = match r.opt_f64("record_limit")? {
            None => s.record_limit,
            // a whole number of bytes, as the other integer settings (`usize_or`): 1.5 is not
            // read as 1
            Some(v) if v.is_finite() && v.fract() != 0.0 => {
                return Err(Error::Config {
                    key: r.path("record_limit"),
                    message: format!(
                        "expected an integer number of bytes (1 to 1.8e19), got {}",
                        float(v)
                    ),
                })
            }
            Some(v) if (1.0..1.8e19).contains(&v) => Some(v as u64),
            Some(v) => {
                return Err(Error::InvalidParameter {
                    name: "record_limit".into(),
                    value: v,
                    requirement: "an integer number of bytes from 1 to 1.8e19",
                })
            }
        };
        Ok(s)
    }

    /// Appends the settings' keys to a root table, as [`read`](Self::read) reads them back.
    pub fn write(&self, root: Value, keys: SettingsKeys) -> Value {
        let mut v = root
            .with("dt", self.dt)
            .with("duration", self.duration)
            .with("record_every", self.record_every)
            .with("divergence_limit", self.divergence_limit);
        if keys == SettingsKeys::All {
            v = v.with("closure_limit", self.closure_limit);
        }
        v = v
            .with("kernel", self.kernel.name())
            .with("threads", self.threads);
        match self.record_limit {
            Some(l) => v.with("record_limit", l as f64),
            None => v,
        }
    }
}

// ---- realistic sensors and motors (sim::sensing): the `[sensors]` and `[motors]` tables ----

/// The agents' sensors between the plant and the controllers (`[sensors]`): Gaussian noise and
/// bias on the wrist force sensors and the joint encoders, and a sample period (zero-order
/// hold) below the control rate. All off by default: a reading is then the plant's, bitwise.
/// The noise is seeded (one stream per agent), so a run is repeatable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorSettings {
    /// `sensors.wrist_force_noise`: standard deviation per axis of the wrist force reading, N.
    /// Default 0.
    pub wrist_force_noise: f64,
    /// `sensors.wrist_force_bias`: a constant offset of the wrist force reading, world frame,
    /// [N, N]. Default [0, 0].
    pub wrist_force_bias: [f64; 2],
    /// `sensors.encoder_noise`: standard deviation of every joint encoder (both wheels, both arm
    /// joints, the passive grasp joint), rad. Default 0.
    pub encoder_noise: f64,
    /// `sensors.encoder_bias`: a constant offset of every joint encoder, rad. Default 0.
    pub encoder_bias: f64,
    /// `sensors.rate_noise`: standard deviation of every joint rate reading (wheels, arm joints,
    /// grasp joint), rad/s. Default 0.
    pub rate_noise: f64,
    /// `sensors.sample_period`: the sensors are read every `sample_period` s and held in between
    /// (a whole multiple of `dt`; 0: every control period). Default 0.
    pub sample_period: f64,
    /// `sensors.seed`: the noise's seed (agent i draws from its own stream). Default 0.
    pub seed: u64,
}

impl Default for SensorSettings {
    fn default() -> Self {
        SensorSettings {
            wrist_force_noise: 0.0,
            wrist_force_bias: [0.0; 2],
            encoder_noise: 0.0,
            encoder_bias: 0.0,
            rate_noise: 0.0,
            sample_period: 0.0,
            seed: 0,
        }
    }
}

/// The motors between the controllers and the plant (`[motors]`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorSettings {
    /// `motors.torque_limit`: the largest torque magnitude of each motor `[right wheel, left
    /// wheel, shoulder, elbow]`, N m (one number for all); a command beyond it is saturated
    /// (clipped) and recorded as such. Default: none (the key absent).
    pub torque_limit: Option<[f64; 4]>,
}

impl SensorSettings {
    /// Does any sensor differ from the plant's exact, every-period reading?
    pub fn is_active(&self) -> bool {
        *self
            != SensorSettings {
                seed: self.seed,
                ..SensorSettings::default()
            }
    }

    /// Every value finite, noises non-negative, magnitudes at most 1e12, the sample period a
    /// whole multiple of `dt` (or 0).
    pub fn validate(&self, dt: f64) -> Result<()> {
        let big = crate::model::params::MAX_PARAM_MAGNITUDE;
        for (name, v) in [
            ("sensors.wrist_force_noise", self.wrist_force_noise),
            ("sensors.encoder_noise", self.encoder_noise),
            ("sensors.rate_noise", self.rate_noise),
            ("sensors.sample_period", self.sample_period),
        ] {
            if !(v.is_finite() && (0.0..=big).contains(&v)) {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    value: v,
                    requirement: "finite, non-negative and at most 1e12",
                });
            }
        }
        for (name, v) in [
            ("sensors.wrist_force_bias", self.wrist_force_bias[0]),
            ("sensors.wrist_force_bias", self.wrist_force_bias[1]),
            ("sensors.encoder_bias", self.encoder_bias),
        ] {
            if !(v.is_finite() && v.abs() <= big) {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    value: v,
                    requirement: "finite and at most 1e12 in magnitude",
                });
            }
        }
        let k = self.sample_period / dt;
        if self.sample_period > 0.0 && !(k >= 0.5 && (k - k.round()).abs() <= 1e-6 * k.max(1.0)) {
            return Err(Error::InvalidParameter {
                name: "sensors.sample_period".into(),
                value: self.sample_period,
                requirement: "0 or a whole multiple of dt",
            });
        }
        Ok(())
    }

    /// The sample period in control periods (1: every period).
    pub fn hold_steps(&self, dt: f64) -> usize {
        if self.sample_period > 0.0 {
            ((self.sample_period / dt).round() as usize).max(1)
        } else {
            1
        }
    }

    /// Reads the `[sensors]` table over `base`.
    pub fn read(t: &mut TableReader<'_>, base: SensorSettings) -> Result<Self> {
        let mut s = base;
        s.wrist_force_noise = t.f64_or("wrist_force_noise", s.wrist_force_noise)?;
        s.wrist_force_bias = t.array_or("wrist_force_bias", s.wrist_force_bias, true)?;
        s.encoder_noise = t.f64_or("encoder_noise", s.encoder_noise)?;
        s.encoder_bias = t.f64_or("encoder_bias", s.encoder_bias)?;
        s.rate_noise = t.f64_or("rate_noise", s.rate_noise)?;
        s.sample_period = t.f64_or("sample_period", s.sample_period)?;
        let seed = t.f64_or("seed", s.seed as f64)?;
        if !(seed.is_finite() && seed >= 0.0 && seed.fract() == 0.0 && seed <= 9.0e15) {
            return Err(Error::Config {
                key: t.path("seed"),
                message: format!(
                    "expected a whole number from 0 to 9e15, got {}",
                    float(seed)
                ),
            });
        }
        s.seed = seed as u64;
        Ok(s)
    }

    /// The `[sensors]` table.
    pub fn write(&self) -> Value {
        Value::table()
            .with("wrist_force_noise", self.wrist_force_noise)
            .with("wrist_force_bias", self.wrist_force_bias)
            .with("encoder_noise", self.encoder_noise)
            .with("encoder_bias", self.encoder_bias)
            .with("rate_noise", self.rate_noise)
            .with("sample_period", self.sample_period)
            .with("seed", self.seed as f64)
    }
}

impl MotorSettings {
    /// Limits positive and finite (at most 1e12).
    pub fn validate(&self) -> Result<()> {
        for v in self.torque_limit.iter().flatten() {
            if !(v.is_finite() && *v > 0.0 && *v <= crate::model::params::MAX_PARAM_MAGNITUDE) {
                return Err(Error::InvalidParameter {
                    name: "motors.torque_limit".into(),
                    value: *v,
                    requirement: "positive, finite and at most 1e12 (N m)",
                });
            }
        }
        Ok(())
    }

    /// Reads the `[motors]` table over `base`.
    pub fn read(t: &mut TableReader<'_>, base: MotorSettings) -> Result<Self> {
        let limit = match base.torque_limit {
            Some(l) => Some(t.array_or("torque_limit", l, true)?),
            None if t.has("torque_limit") => Some(t.array_or("torque_limit", [0.0; 4], true)?),
            None => None,
        };
        Ok(MotorSettings {
            torque_limit: limit,
        })
    }

    /// The `[motors]` table (empty without limits).
    pub fn write(&self) -> Value {
        match self.torque_limit {
            Some(l) => Value::table().with("torque_limit", l.to_vec()),
            None => Value::table(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(v: &Value, keys: SettingsKeys) -> Result<RunSettings> {
        let mut r = TableReader::new("", v)?;
        let s = RunSettings::read(&mut r, RunSettings::default(), keys)?;
        r.finish()?;
        s.validate()?;
        Ok(s)
    }

    #[test]
    fn reads_back_what_it_writes() {
        let s = RunSettings {
            dt: 2e-3,
            duration: 3.0,
            record_every: 7,
            divergence_limit: 1e5,
            closure_limit: 2e-3,
            record_limit: Some(123_456),
            kernel: KernelChoice::Sse2,
            threads: 2,
        };
        assert_eq!(
            read(
                &s.write(Value::table(), SettingsKeys::All),
                SettingsKeys::All
            )
            .unwrap(),
            s
        );
        assert_eq!(s.steps(), 1500);
        assert_eq!(s.record_capacity(), 1500 / 7 + 2);
    }

    #[test]
    fn bad_settings_name_their_key() {
        for (key, value, expect) in [
            ("dt", Value::Number(0.0), "dt"),
            ("duration", Value::Number(f64::NAN), "duration"),
            ("duration", Value::Number(1e-4), "0 steps"),
            ("duration", Value::Number(1e8), "1e10 steps"),
            ("record_every", Value::Number(0.0), "record_every"),
            ("divergence_limit", Value::Number(-1.0), "divergence_limit"),
            (
                "closure_limit",
                Value::Number(f64::INFINITY),
                "closure_limit",
            ),
            ("record_limit", Value::Number(0.5), "record_limit"),
            (
                "record_limit",
                Value::Number(1.5),
                "`record_limit`: expected an integer number of bytes (1 to 1.8e19), got 1.5",
            ),
            (
                "record_every",
                Value::Number(-1.0),
                "`record_every`: expected a positive integer, got -1",
            ),
            (
                "record_every",
                Value::Number(2.5),
                "`record_every`: expected a positive integer, got 2.5",
            ),
            (
                "threads",
                Value::Number(-3.0),
                "`threads`: expected an integer from 1 to 1024, got -3",
            ),
            ("dt", Value::Text("fast".into()), "dt"),
            // extreme values print in exponent form, not as a 300-digit decimal
            ("duration", Value::Number(1e-300), "`duration` = 1e-300 s"),
            ("record_every", Value::Number(-1e300), "got -1e300"),
            ("record_limit", Value::Number(1e-300), "record_limit"),
        ] {
            let v = Value::table().with(key, value);
            let m = read(&v, SettingsKeys::All).unwrap_err().to_string();
            assert!(m.contains(expect), "{key}: {m}");
            assert!(
                m.len() < 200,
                "{key}: a message of {} characters: {m}",
                m.len()
            );
        }
    }

    #[test]
    fn closure_limit_is_an_unknown_key_without_a_closed_chain() {
        let v = Value::table().with("closure_limit", 1e-3);
        assert!(read(&v, SettingsKeys::All).is_ok());
        let m = read(&v, SettingsKeys::NoClosure).unwrap_err().to_string();
        assert!(
            m.contains("closure_limit") && m.contains("unknown key"),
            "{m}"
        );
    }
}
