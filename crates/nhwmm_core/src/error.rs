//! The one error type of nhwmm. Every variant carries what is needed to say what went wrong.

use std::fmt;

/// Errors of nhwmm. Messages name the quantity, what was expected and what came.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Error {
    /// A parameter is outside its physical range (non-positive mass, negative inertia, NaN ...).
    InvalidParameter {
        name: String,
        value: f64,
        requirement: &'static str,
    },
    /// An input array holds NaN or infinity.
    NonFinite { quantity: String },
    /// An input has the wrong length or shape.
    SizeMismatch {
        quantity: String,
        expected: String,
        got: String,
    },
    /// A collective needs at least two agents.
    TooFewAgents { got: usize },
    /// Two grasp points coincide, or the grasps are so nearly collinear that the virtual truss cannot be braced.
    DegenerateGrasp { agents: Vec<usize>, reason: String },
    /// A grasp point cannot be reached by its agent's arm from the base start pose.
    Unreachable {
        agent: usize,
        distance: f64,
        min: f64,
        max: f64,
    },
    /// A matrix that must be invertible is not (to the stated tolerance).
    Singular { what: String },
    /// The simulation produced a non-finite or huge value.
    Diverged {
        time: f64,
        step: usize,
        quantity: String,
        agent: Option<usize>,
    },
    /// A configuration key or value is invalid (unknown key, wrong type).
    Config { key: String, message: String },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::InvalidParameter { name, value, requirement } => {
                write!(f, "parameter `{name}` must be {requirement}, got {value}")
            }
            Error::NonFinite { quantity } => write!(f, "`{quantity}` contains NaN or infinity"),
            Error::SizeMismatch { quantity, expected, got } => {
                write!(f, "`{quantity}`: expected {expected}, got {got}")
            }
            Error::TooFewAgents { got } => {
                write!(f, "a collective needs at least 2 agents, got {got}")
            }
            Error::DegenerateGrasp { agents, reason } => {
                write!(f, "degenerate grasp (agents {agents:?}): {reason}")
            }
            Error::Unreachable { agent, distance, min, max } => write!(
                f,
                "agent {agent}: grasp point is {distance:.4} m from the arm's shoulder, \
                 outside the reachable annulus [{min:.4}, {max:.4}] m"
            ),
            Error::Singular { what } => write!(f, "singular matrix: {what}"),
            Error::Diverged { time, step, quantity, agent } => match agent {
                Some(i) => write!(
                    f,
                    "simulation diverged at t = {time:.6} s (step {step}): `{quantity}` of agent {i} is NaN, infinite or huge"
                ),
                None => write!(
                    f,
                    "simulation diverged at t = {time:.6} s (step {step}): `{quantity}` is NaN, infinite or huge"
                ),
            },
            Error::Config { key, message } => write!(f, "config key `{key}`: {message}"),
        }
    }
}

impl std::error::Error for Error {}

/// Result alias of nhwmm.
pub type Result<T> = std::result::Result<T, Error>;

/// Checks that every value is finite, naming `quantity` otherwise.
pub fn check_finite<'a>(quantity: &str, values: impl IntoIterator<Item = &'a f64>) -> Result<()> {
    if values.into_iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Error::NonFinite {
            quantity: quantity.to_string(),
        })
    }
}
