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
    /// A scenario asks for what cannot be done: a goal no collision-free path reaches, a gap
    /// narrower than the narrowest formation the arms allow. `reason` names it.
    Infeasible { reason: String },
    /// Along the reference, a desired end-effector leaves its arm's reachable annulus (kept
    /// `margin` m inside its edges) around the desired base path, at `time` s. `[min, max]` is
    /// the distance allowed, the annulus `[|l_1 - l_2|, l_1 + l_2]` less `margin` at both edges:
    /// empty (`min > max`) when the shorter link is under `margin`, and then no grasp is.
    OutOfReach {
        agent: usize,
        time: f64,
        distance: f64,
        min: f64,
        max: f64,
        margin: f64,
    },
    /// A derived base path reverses direction (a cusp) at `time` s: the payload's carrier turns
    /// with `turn_radius` m (`|v_c| / |psi_c'|`), tighter than the agent's `offset` m from it.
    BaseCusp {
        agent: usize,
        time: f64,
        turn_radius: f64,
        offset: f64,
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
    /// A run was stopped by its [`Monitor`](crate::sim::Monitor) (Ctrl-C, a stop flag) at `time`
    /// (s) after `step` steps; the outcome's record holds every sample up to then.
    Interrupted { time: f64, step: usize },
    /// A buffer would not fit in memory: `bytes` needed, `limit` allowed (see [`crate::memory`]);
    /// refused before allocating, or (`limit` 0) the allocator said no.
    OutOfMemory {
        what: String,
        bytes: u64,
        limit: u64,
        remedy: String,
    },
    /// The system refused to start worker thread `index` of a pool of `threads`
    /// ([`crate::parallel::Workers::new`]); `reason` is what it said (a thread or memory limit).
    ThreadSpawn {
        index: usize,
        threads: usize,
        reason: String,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::InvalidParameter {
                name,
                value,
                requirement,
            } => {
                write!(
                    f,
                    "parameter `{name}` must be {requirement}, got {}",
                    float(*value)
                )
            }
            Error::NonFinite { quantity } => write!(f, "`{quantity}` contains NaN or infinity"),
            Error::SizeMismatch {
                quantity,
                expected,
                got,
            } => {
                write!(f, "`{quantity}`: expected {expected}, got {got}")
            }
            Error::TooFewAgents { got } => {
                write!(f, "a collective needs at least 2 agents, got {got}")
            }
            Error::DegenerateGrasp { agents, reason } => {
                write!(f, "degenerate grasp (agents {agents:?}): {reason}")
            }
            Error::OutOfReach {
                agent,
                time,
                distance,
                min,
                max,
                margin,
            } => {
                let (t, d, m) = (float4(*time), float4(*distance), float4(*margin));
                write!(
                    f,
                    "agent {agent}: at t = {t} s the desired end-effector (its grasp point on \
                     the payload reference) is {d} m from the arm's shoulder"
                )?;
                if min > max {
                    // the shorter link under the margin: no distance is allowed at all
                    write!(
                        f,
                        ", and no distance is allowed: the arm's reachable annulus [{}, {}] m \
                         (twice its shorter link wide) is narrower than twice the {m} m kept \
                         inside its edges; lengthen the shorter of the agent's link1_length \
                         and link2_length beyond {m} m",
                        float4(*min - *margin),
                        float4(*max + *margin)
                    )
                } else {
                    write!(
                        f,
                        " on the desired base path, outside the reachable annulus [{}, {}] m \
                         kept {m} m inside its edges; change the agent's base_offset or grasp, \
                         or the reference",
                        float4(*min),
                        float4(*max)
                    )
                }
            }
            Error::BaseCusp {
                agent,
                time,
                turn_radius,
                offset,
            } => write!(
                f,
                "agent {agent}: its base path reverses direction at t = {} s (a cusp: the \
                 payload's carrier turns with radius {} m, tighter than the agent's offset {} m \
                 from it); widen the turn, slow the heading, or give the agent \
                 base_path = \"line\"",
                float4(*time),
                float4(*turn_radius),
                float4(*offset)
            ),
            Error::Unreachable {
                agent,
                distance,
                min,
                max,
            } => write!(
                f,
                "agent {agent}: grasp point is {} m from the arm's shoulder, \
                 outside the reachable annulus [{}, {}] m",
                float4(*distance),
                float4(*min),
                float4(*max)
            ),
            Error::Singular { what } => write!(f, "singular matrix: {what}"),
            Error::Infeasible { reason } => write!(f, "infeasible scenario: {reason}"),
            Error::Diverged {
                time,
                step,
                quantity,
                agent,
            } => {
                write!(f, "simulation diverged at t = {time:.6} s (step {step}): ")?;
                // a quantity that is itself an error message already quotes what it names
                match (quantity.contains('`'), agent) {
                    (true, Some(i)) => write!(f, "agent {i}: {quantity}"),
                    (true, None) => write!(f, "{quantity}"),
                    (false, Some(i)) => {
                        write!(
                            f,
                            "`{quantity}` of agent {i} is NaN, infinite or beyond its limit"
                        )
                    }
                    (false, None) => write!(f, "`{quantity}` is NaN, infinite or beyond its limit"),
                }
            }
            Error::Config { key, message } => write!(f, "config key `{key}`: {message}"),
            Error::Interrupted { time, step } => {
                write!(f, "run interrupted at t = {time:.6} s (step {step})")
            }
            Error::OutOfMemory {
                what,
                bytes,
                limit: 0,
                remedy,
            } => write!(
                f,
                "{what}: {} needed, which the allocator could not give; {remedy}",
                human_bytes(*bytes)
            ),
            Error::OutOfMemory {
                what,
                bytes,
                limit,
                remedy,
            } => write!(
                f,
                "{what}: {} needed, more than the {} allowed; {remedy}",
                human_bytes(*bytes),
                human_bytes(*limit)
            ),
            Error::ThreadSpawn {
                index,
                threads,
                reason,
            } => write!(
                f,
                "could not start worker thread {index} of {threads}: {reason}; use fewer threads"
            ),
        }
    }
}

impl std::error::Error for Error {}

/// `x` as Rust prints it, or in `{:e}` form (`1e300`, `2.5e-7`) when `|x| >= 1e6` or
/// `0 < |x| < 1e-3`, so a message never holds a 300-digit decimal.
pub fn float(x: f64) -> String {
    if needs_exponent(x) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// As [`float`], with 4 decimals in the plain range (lengths in metres).
pub fn float4(x: f64) -> String {
    if needs_exponent(x) {
        format!("{x:.4e}")
    } else {
        format!("{x:.4}")
    }
}

fn needs_exponent(x: f64) -> bool {
    x.is_finite() && x != 0.0 && (x.abs() >= 1e6 || x.abs() < 1e-3)
}

/// `bytes` for people: "512 bytes", "15.3 MB", "21.60 GB".
fn human_bytes(bytes: u64) -> String {
    let b = bytes as f64;
    if b < 1e6 {
        format!("{bytes} bytes")
    } else if b < 1e9 {
        format!("{:.1} MB", b / 1e6)
    } else {
        format!("{:.2} GB", b / 1e9)
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn large_and_small_values_print_in_exponent_form() {
        let e = |v: f64| {
            Error::InvalidParameter {
                name: "ee_kp".into(),
                value: v,
                requirement: "finite",
            }
            .to_string()
        };
        assert_eq!(e(1e300), "parameter `ee_kp` must be finite, got 1e300");
        assert_eq!(e(-2.5e-7), "parameter `ee_kp` must be finite, got -2.5e-7");
        assert_eq!(e(100.0), "parameter `ee_kp` must be finite, got 100");
        assert_eq!(e(0.0), "parameter `ee_kp` must be finite, got 0");
        assert_eq!(e(f64::NAN), "parameter `ee_kp` must be finite, got NaN");
        assert_eq!(
            e(999_999.5),
            "parameter `ee_kp` must be finite, got 999999.5"
        );
        assert_eq!(e(0.001), "parameter `ee_kp` must be finite, got 0.001");
        let u = Error::Unreachable {
            agent: 1,
            distance: 1e300,
            min: 0.05,
            max: 0.7,
        }
        .to_string();
        assert!(
            u.contains("is 1.0000e300 m") && u.contains("[0.0500, 0.7000]"),
            "{u}"
        );
    }
}
