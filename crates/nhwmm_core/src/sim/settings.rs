//! The settings of one run, whatever its plant: the control period, the length, what is
//! recorded and when a run counts as diverged. Read from the scenario's root keys of the same
//! names by [`RunSettings::read`], checked once by [`RunSettings::validate`].

use crate::config::{TableReader, Value};
use crate::error::{Error, Result};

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
                    self.duration, self.dt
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
                requirement: "a number of bytes from 1 to 1.8e19",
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
        s.record_every = r.usize_or("record_every", s.record_every)?;
        s.divergence_limit = r.f64_or("divergence_limit", s.divergence_limit)?;
        if keys == SettingsKeys::All {
            s.closure_limit = r.f64_or("closure_limit", s.closure_limit)?;
        }
        s.record_limit = match r.opt_f64("record_limit")? {
            None => s.record_limit,
            Some(v) if (1.0..1.8e19).contains(&v) => Some(v as u64),
            Some(v) => {
                return Err(Error::InvalidParameter {
                    name: "record_limit".into(),
                    value: v,
                    requirement: "a number of bytes from 1 to 1.8e19",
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
        match self.record_limit {
            Some(l) => v.with("record_limit", l as f64),
            None => v,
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
            ("dt", Value::Text("fast".into()), "dt"),
        ] {
            let v = Value::table().with(key, value);
            let m = read(&v, SettingsKeys::All).unwrap_err().to_string();
            assert!(m.contains(expect), "{key}: {m}");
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
