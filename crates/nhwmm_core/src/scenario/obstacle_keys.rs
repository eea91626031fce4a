//! The obstacle and avoidance keys of a scenario, both ways: the root list `obstacles` and the
//! `control` keys `avoidance`, `safety_distance`, `sensing_range`, `footprint_radius`,
//! `avoidance_kp`, `avoidance_kv` (`docs/scenarios.md`).

use super::convert::{arr2, vec2};
use super::AvoidanceSpec;
use crate::config::{TableReader, Value};
use crate::error::{Error, Result};
use crate::math::Vec2;
use crate::obstacles::{Obstacle, Shape, MAX_OBSTACLES};

/// Reads `obstacles = [{ kind = "circle", center, radius, velocity }, { kind = "polygon",
/// points, velocity }]` from the root table; absent: `current`.
pub(crate) fn read_obstacles(
    r: &mut TableReader<'_>,
    current: &[Obstacle],
) -> Result<Vec<Obstacle>> {
    let Some(list) = r.tables("obstacles")? else {
        return Ok(current.to_vec());
    };
    if list.len() > MAX_OBSTACLES {
        return Err(Error::Config {
            key: "obstacles".into(),
            message: format!("{} obstacles; at most {MAX_OBSTACLES}", list.len()),
        });
    }
    let mut out = Vec::with_capacity(list.len());
    for (i, mut t) in list.into_iter().enumerate() {
        let key = format!("obstacles[{i}]");
        let kind = t.text_or("kind", "")?;
        let velocity = vec2(t.array_or("velocity", [0.0, 0.0], false)?);
        let shape = match kind.as_str() {
            "circle" => Shape::Circle {
                center: vec2(required(&mut t, "center")?),
                radius: t.opt_f64("radius")?.ok_or_else(|| missing(&t, "radius"))?,
            },
            "polygon" => Shape::Polygon {
                points: read_points(&mut t)?,
            },
            other => {
                return Err(Error::Config {
                    key: t.path("kind"),
                    message: format!("unknown obstacle kind `{other}`; known: circle, polygon"),
                })
            }
        };
        t.finish()?;
        let mut o = Obstacle { shape, velocity };
        o.validate(&key)?;
        out.push(o);
    }
    Ok(out)
}

fn missing(t: &TableReader<'_>, key: &str) -> Error {
    Error::Config {
        key: t.path(key),
        message: "required".into(),
    }
}

fn required(t: &mut TableReader<'_>, key: &str) -> Result<[f64; 2]> {
    if !t.has(key) {
        return Err(missing(t, key));
    }
    t.array_or(key, [0.0, 0.0], false)
}

/// `points = [[x, y], ...]`.
fn read_points(t: &mut TableReader<'_>) -> Result<Vec<Vec2>> {
    let path = t.path("points");
    let Some(v) = t.value("points") else {
        return Err(missing(t, "points"));
    };
    let Value::List(items) = v else {
        return Err(Error::Config {
            key: path,
            message: "expected a list of [x, y] points".into(),
        });
    };
    items
        .iter()
        .enumerate()
        .map(|(k, p)| match p {
            Value::List(xy) => match xy.as_slice() {
                [Value::Number(x), Value::Number(y)] => Ok(Vec2::new(*x, *y)),
                _ => Err(Error::Config {
                    key: format!("{path}[{k}]"),
                    message: "expected 2 numbers [x, y]".into(),
                }),
            },
            _ => Err(Error::Config {
                key: format!("{path}[{k}]"),
                message: "expected 2 numbers [x, y]".into(),
            }),
        })
        .collect()
}

/// Reads the avoidance keys of the `control` table over `spec`.
pub(crate) fn read_avoidance(
    t: &mut TableReader<'_>,
    spec: AvoidanceSpec,
) -> Result<AvoidanceSpec> {
    let mut a = spec;
    let mode = t.text_or("avoidance", if a.enabled { "on" } else { "off" })?;
    a.enabled = match mode.as_str() {
        "on" => true,
        "off" => false,
        other => {
            return Err(Error::Config {
                key: t.path("avoidance"),
                message: format!("unknown mode `{other}`; known: on, off"),
            })
        }
    };
    let s = &mut a.settings;
    s.safety_distance = t.f64_or("safety_distance", s.safety_distance)?;
    s.footprint_radius = t.f64_or("footprint_radius", s.footprint_radius)?;
    s.kp = t.f64_or("avoidance_kp", s.kp)?;
    s.kv = t.f64_or("avoidance_kv", s.kv)?;
    a.sensing_range = t.f64_or("sensing_range", a.sensing_range)?;
    Ok(a)
}

/// The avoidance keys, appended to the `control` table `control`.
pub(crate) fn write_avoidance(control: Value, a: &AvoidanceSpec) -> Value {
    control
        .with("avoidance", if a.enabled { "on" } else { "off" })
        .with("safety_distance", a.settings.safety_distance)
        .with("footprint_radius", a.settings.footprint_radius)
        .with("sensing_range", a.sensing_range)
        .with("avoidance_kp", a.settings.kp)
        .with("avoidance_kv", a.settings.kv)
}

/// The obstacles as the list `obstacles` reads.
pub(crate) fn write_obstacles(obstacles: &[Obstacle]) -> Value {
    Value::List(
        obstacles
            .iter()
            .map(|o| {
                let t = match &o.shape {
                    Shape::Circle { center, radius } => Value::table()
                        .with("kind", "circle")
                        .with("center", arr2(center))
                        .with("radius", *radius),
                    Shape::Polygon { points } => Value::table().with("kind", "polygon").with(
                        "points",
                        Value::List(points.iter().map(|p| Value::from(arr2(p))).collect()),
                    ),
                };
                t.with("velocity", arr2(&o.velocity))
            })
            .collect(),
    )
}

impl AvoidanceSpec {
    /// Checks the settings, naming the key.
    pub fn validate(&self) -> Result<()> {
        let s = &self.settings;
        for (name, v) in [
            ("control.safety_distance", s.safety_distance),
            ("control.footprint_radius", s.footprint_radius),
            ("control.sensing_range", self.sensing_range),
            ("control.avoidance_kp", s.kp),
            ("control.avoidance_kv", s.kv),
        ] {
            if !(0.0..=crate::control::MAX_GAIN_MAGNITUDE).contains(&v) {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    value: v,
                    requirement: "finite, non-negative and at most 1e12",
                });
            }
        }
        Ok(())
    }
}

/// Adds the avoidance keys to the `control` table of a scenario's Value tree `v`.
pub(crate) fn append_avoidance(v: Value, a: &AvoidanceSpec) -> Value {
    match v {
        Value::Table(entries) => Value::Table(
            entries
                .into_iter()
                .map(|(k, c)| {
                    if k == "control" {
                        let c = write_avoidance(c, a);
                        (k, c)
                    } else {
                        (k, c)
                    }
                })
                .collect(),
        ),
        other => other,
    }
}

/// Default speed (m/s) and acceleration limit (m/s^2) of a planned reference.
const PLANNED_SPEED: f64 = 0.1;
const PLANNED_ACCEL: f64 = 0.1;

/// `reference.kind = "planned"`: `start`, `goal` ([x, y], m), `footprint_radius` (the
/// collective's footprint disc about the payload's reference point, m), `resolution`,
/// `spacing` (m), `speed`, `accel`: the waypoint path [`crate::planner::plan_path`] finds
/// around the scenario's fixed obstacles.
pub(crate) fn read_planned(
    t: &mut TableReader<'_>,
    obstacles: &[Obstacle],
) -> Result<crate::trajectory::Waypoints> {
    let start = vec2(required(t, "start")?);
    let goal = vec2(required(t, "goal")?);
    let radius = t
        .opt_f64("footprint_radius")?
        .ok_or_else(|| missing(t, "footprint_radius"))?;
    // named here: the planner knows it only as its footprint's radius
    if !(radius >= 0.0 && radius.is_finite()) {
        return Err(Error::InvalidParameter {
            name: t.path("footprint_radius"),
            value: radius,
            requirement: "finite and >= 0 (m)",
        });
    }
    let mut req = crate::planner::PlanRequest::new(start, goal, radius);
    req.key_prefix = t.path("");
    req.resolution = t.f64_or("resolution", req.resolution)?;
    req.spacing = t.f64_or("spacing", req.spacing)?;
    let speed = t.f64_or("speed", PLANNED_SPEED)?;
    let accel = t.f64_or("accel", PLANNED_ACCEL)?;
    crate::planner::plan_path(obstacles, &req, speed, accel)
}

/// A planned path from a table of the `reference.kind = "planned"` keys (without `kind`) and an
/// `obstacles` list: what `nhwmm.plan_path` calls. Unknown keys are errors.
pub fn plan_from_value(v: &Value) -> Result<crate::trajectory::Waypoints> {
    let mut r = TableReader::new("", v)?;
    let obstacles = read_obstacles(&mut r, &[])?;
    let w = read_planned(&mut r, &obstacles)?;
    r.finish()?;
    Ok(w)
}

/// `formation_scale = [[t, scale], ...]` (s, 1): the formation's shape change.
pub(crate) fn read_scale(
    r: &mut TableReader<'_>,
) -> Result<Option<crate::formation_shape::FormationScale>> {
    let Some(v) = r.value("formation_scale") else {
        return Ok(None);
    };
    let key = "formation_scale";
    let Value::List(items) = v else {
        return Err(Error::Config {
            key: key.into(),
            message: "expected a list of [t, scale] pairs".into(),
        });
    };
    let knots = items
        .iter()
        .enumerate()
        .map(|(k, p)| match p {
            Value::List(ts) => match ts.as_slice() {
                [Value::Number(t), Value::Number(s)] => Ok((*t, *s)),
                _ => Err(Error::Config {
                    key: format!("{key}[{k}]"),
                    message: "expected [t, scale] (s, 1)".into(),
                }),
            },
            _ => Err(Error::Config {
                key: format!("{key}[{k}]"),
                message: "expected [t, scale] (s, 1)".into(),
            }),
        })
        .collect::<Result<Vec<_>>>()?;
    crate::formation_shape::FormationScale::new(knots, key).map(Some)
}
