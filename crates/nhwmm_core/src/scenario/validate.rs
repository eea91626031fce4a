//! Checking a scenario: everything that can be checked without building it.

use super::{BasePathSpec, Scenario};
use crate::error::{Error, Result};
use crate::math::Vec2;
use crate::trajectory::{Heading, Path};

impl Scenario {
    /// Checks everything that can be checked without building. (Whether the record fits in
    /// memory is checked when the run starts, on the settings it runs with.)
    pub fn validate(&self) -> Result<()> {
        self.run.validate()?;
        self.plant.validate()?;
        if self.agents.len() < 2 {
            return Err(Error::TooFewAgents {
                got: self.agents.len(),
            });
        }
        self.payload.validate("payload")?;
        self.payload_estimate
            .validate("payload")
            .map_err(|e| match e {
                Error::InvalidParameter {
                    name,
                    value,
                    requirement,
                } => Error::InvalidParameter {
                    name: name.replace("payload.", "payload.estimated_"),
                    value,
                    requirement,
                },
                other => other,
            })?;
        self.payload_gains.validate()?;
        self.adaptation.validate(&self.payload_estimate)?;
        self.sensors.validate(self.run.dt)?;
        self.motors.validate()?;
        self.agent_gains.validate()?;
        self.avoidance.validate()?;
        // the other kinds and the sampled or tangent heading are checked when read
        if let Path::LineSine(l) = &self.reference.position {
            l.validate("reference")?;
        }
        let (heading, heading_rate) = match self.reference.heading {
            Heading::Rate { heading, rate } => (heading, rate),
            _ => (0.0, 0.0),
        };
        crate::error::check_finite("reference.heading", [heading, heading_rate].iter())?;
        crate::error::check_finite("payload.initial_offset", self.initial_payload_offset.iter())?;
        let m = 2 * self.agents.len() - 3;
        if let Some(sq) = self.squeeze {
            crate::error::check_finite("control.squeeze", [sq].iter())?;
        } else if self.internal_force.len() != m {
            return Err(Error::SizeMismatch {
                quantity: "control.internal_force".into(),
                expected: format!("{m} values (2N - 3) or one"),
                got: format!("{}", self.internal_force.len()),
            });
        }
        if self.squeeze.is_none() {
            crate::error::check_finite("control.internal_force", self.internal_force.iter())?;
        }
        // magnitudes: beyond 1e12 (the parameters' bound) the first step's products overflow
        let set_point: &[f64] = if self.squeeze.is_none() {
            &self.internal_force
        } else {
            &[]
        };
        let bounded: [(&str, &[f64]); 5] = [
            ("reference.heading", std::slice::from_ref(&heading)),
            (
                "reference.heading_rate",
                std::slice::from_ref(&heading_rate),
            ),
            (
                "payload.initial_offset",
                self.initial_payload_offset.as_slice(),
            ),
            ("control.squeeze", self.squeeze.as_slice()),
            ("control.internal_force", set_point),
        ];
        for (name, values) in bounded {
            if let Some(&v) = values
                .iter()
                .find(|v| !(v.abs() <= crate::model::params::MAX_PARAM_MAGNITUDE))
            {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    value: v,
                    requirement: "finite and at most 1e12 in magnitude",
                });
            }
        }
        for (i, a) in self.agents.iter().enumerate() {
            a.params
                .validate()
                .map_err(|e| prefix(e, &format!("agents[{i}].params")))?;
            a.model
                .validate()
                .map_err(|e| prefix(e, &format!("agents[{i}].model")))?;
            let (path_fields, path_values): (&[&str], [Vec2; 2]) = match a.base_path {
                BasePathSpec::Derived { offset } => (&["base_offset"], [offset, offset]),
                BasePathSpec::Line { start, velocity } => {
                    (&["base_start", "base_velocity"], [start, velocity])
                }
            };
            let fields = [
                ("grasp", a.grasp),
                ("initial_base_offset", a.initial_base_offset),
            ]
            .into_iter()
            .chain(path_fields.iter().copied().zip(path_values));
            for (name, v) in fields {
                crate::error::check_finite(&format!("agents[{i}].{name}"), v.iter())?;
            }
            if let Some(h) = a.initial_heading {
                crate::error::check_finite(&format!("agents[{i}].initial_heading"), [h].iter())?;
            }
            if a.elbow != 1.0 && a.elbow != -1.0 {
                return Err(Error::InvalidParameter {
                    name: format!("agents[{i}].elbow"),
                    value: a.elbow,
                    requirement: "+1 or -1",
                });
            }
        }
        Ok(())
    }
}

pub(crate) fn prefix(e: Error, path: &str) -> Error {
    match e {
        Error::InvalidParameter {
            name,
            value,
            requirement,
        } => Error::InvalidParameter {
            name: format!("{path}.{name}"),
            value,
            requirement,
        },
        other => other,
    }
}
