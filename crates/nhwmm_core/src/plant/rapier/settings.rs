//! The settings of the rapier plant, the `[rapier]` table of a scenario (`docs/rapier.md`).
//! Plain data: compiled with or without the `rapier` feature, so that a scenario naming the
//! rapier plant reads and round-trips either way (running it needs the feature).

use crate::error::{Error, Result};

/// How the rapier plant steps and what its wheels grip with. Every field: unit, default, range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RapierSettings {
    /// Coulomb friction coefficient between the wheels and the ground (the casters are
    /// frictionless). Default 1.0; finite and > 0 (at most 100).
    pub friction: f64,
    /// Rapier steps per control period: each runs collision detection and the solver with
    /// `dt / substeps`, the controller's torques held. Default 4; 1 to 64.
    pub substeps: usize,
    /// Rapier's solver iterations per step (`IntegrationParameters::num_solver_iterations`; in
    /// rapier's TGS-soft solver each one is an internal substep of `dt / (substeps * iterations)`
    /// with its own integration). Default 20 (10 lets case I diverge in its first 10 ms: the light
    /// wheels between the base's joints and the ground contact need the iterations); 1 to 100.
    pub iterations: usize,
}

impl Default for RapierSettings {
    fn default() -> Self {
        RapierSettings {
            friction: 1.0,
            substeps: 4,
            iterations: 20,
        }
    }
}

/// The largest friction coefficient accepted.
pub const MAX_FRICTION: f64 = 100.0;
/// The most rapier steps per control period.
pub const MAX_SUBSTEPS: usize = 64;
/// The most solver iterations per rapier step.
pub const MAX_ITERATIONS: usize = 100;

impl RapierSettings {
    /// Checks every field; the error names the key (`rapier.friction`, ...).
    pub fn validate(&self) -> Result<()> {
        if !(self.friction > 0.0 && self.friction <= MAX_FRICTION) {
            return Err(Error::Config {
                key: "rapier.friction".into(),
                message: format!(
                    "must be finite, > 0 and at most {MAX_FRICTION}, got {}",
                    crate::error::float(self.friction)
                ),
            });
        }
        if !(1..=MAX_SUBSTEPS).contains(&self.substeps) {
            return Err(Error::Config {
                key: "rapier.substeps".into(),
                message: format!("must be 1 to {MAX_SUBSTEPS}, got {}", self.substeps),
            });
        }
        if !(1..=MAX_ITERATIONS).contains(&self.iterations) {
            return Err(Error::Config {
                key: "rapier.iterations".into(),
                message: format!("must be 1 to {MAX_ITERATIONS}, got {}", self.iterations),
            });
        }
        Ok(())
    }
}

/// Which plant a scenario runs on (`plant = "analytic" | "rapier"`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum PlantChoice {
    /// The exact closed chain the controllers were derived from ([`crate::plant::ClosedChain`]).
    #[default]
    Analytic,
    /// The multibody contact model on rapier (`docs/rapier.md`), with its settings.
    Rapier(RapierSettings),
}

impl PlantChoice {
    /// The TOML name: `"analytic"` or `"rapier"`.
    pub fn name(&self) -> &'static str {
        match self {
            PlantChoice::Analytic => "analytic",
            PlantChoice::Rapier(_) => "rapier",
        }
    }

    /// The rapier settings (the defaults for the analytic plant, which has none).
    pub fn rapier_settings(&self) -> RapierSettings {
        match self {
            PlantChoice::Analytic => RapierSettings::default(),
            PlantChoice::Rapier(s) => *s,
        }
    }

    /// Checks the rapier settings.
    pub fn validate(&self) -> Result<()> {
        match self {
            PlantChoice::Analytic => Ok(()),
            PlantChoice::Rapier(s) => s.validate(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_setting_out_of_range_is_named() {
        assert!(RapierSettings::default().validate().is_ok());
        let huge = RapierSettings {
            friction: 1e300,
            ..Default::default()
        };
        let m = huge.validate().unwrap_err().to_string();
        assert!(m.ends_with("got 1e300"), "{m}");
        let bad = [
            (
                RapierSettings {
                    friction: 0.0,
                    ..Default::default()
                },
                "rapier.friction",
            ),
            (
                RapierSettings {
                    friction: f64::NAN,
                    ..Default::default()
                },
                "rapier.friction",
            ),
            (
                RapierSettings {
                    friction: f64::INFINITY,
                    ..Default::default()
                },
                "rapier.friction",
            ),
            (
                RapierSettings {
                    substeps: 0,
                    ..Default::default()
                },
                "rapier.substeps",
            ),
            (
                RapierSettings {
                    substeps: 65,
                    ..Default::default()
                },
                "rapier.substeps",
            ),
            (
                RapierSettings {
                    iterations: 0,
                    ..Default::default()
                },
                "rapier.iterations",
            ),
            (
                RapierSettings {
                    iterations: 101,
                    ..Default::default()
                },
                "rapier.iterations",
            ),
        ];
        for (s, name) in bad {
            match s.validate() {
                Err(Error::Config { key, .. }) => assert_eq!(key, name),
                other => panic!("{s:?}: {other:?}"),
            }
        }
    }
}
