//! The `reference` table: the payload trajectory's kind, its keys and the heading, to and from
//! the [`Value`] tree. Keys of another kind are unknown keys; absent keys keep the base
//! reference's values when it has the same kind, else the documented defaults
//! (`docs/scenarios.md`).

use super::convert::{arr2, vec2};
use crate::config::{TableReader, Value};
use crate::control::PayloadReference;
use crate::error::{Error, Result};
use crate::math::Vec2;
use crate::reference::LineSine;
use crate::trajectory::{
    check_samples, CircularArc, CubicSpline, EndCondition, Heading, Path, Samples, Waypoints,
};

/// Default speed (m/s) and acceleration limit (m/s^2) of `waypoints`.
const WAYPOINT_SPEED: f64 = 0.1;
const WAYPOINT_ACCEL: f64 = 0.1;

/// Reads a [`LineSine`] table (`origin`, `velocity`, `amplitude`, `omega`, `phase`: one number
/// or `[p_x, p_y]`) over `base`.
pub(crate) fn read_line_sine(t: &mut TableReader<'_>, base: LineSine) -> Result<LineSine> {
    Ok(LineSine {
        origin: vec2(t.array_or("origin", arr2(&base.origin), false)?),
        velocity: vec2(t.array_or("velocity", arr2(&base.velocity), false)?),
        amplitude: vec2(t.array_or("amplitude", arr2(&base.amplitude), false)?),
        omega: t.f64_or("omega", base.omega)?,
        phase: vec2(t.array_or("phase", arr2(&base.phase), true)?),
    })
}

/// The `phase` value: one number when both axes share it (the paper's form), else `[p_x, p_y]`.
pub(crate) fn phase_value(p: &Vec2) -> Value {
    if p.x == p.y {
        p.x.into()
    } else {
        arr2(p).into()
    }
}

pub(crate) fn line_sine_value(l: &LineSine) -> Value {
    Value::table()
        .with("origin", arr2(&l.origin))
        .with("velocity", arr2(&l.velocity))
        .with("amplitude", arr2(&l.amplitude))
        .with("omega", l.omega)
        .with("phase", phase_value(&l.phase))
}

fn required_numbers(t: &mut TableReader<'_>, key: &str, kind: &str) -> Result<Vec<f64>> {
    t.numbers(key)?.ok_or_else(|| Error::Config {
        key: t.path(key),
        message: format!("required for reference.kind = \"{kind}\""),
    })
}

/// The most `points` a `waypoints` reference may have: building its path costs about 0.1 ms per
/// point, uninterruptible, so 10^4 points take about a second and 10^6 would hold the process
/// (and Ctrl-C) for minutes.
pub const MAX_WAYPOINTS: usize = 10_000;

fn read_points(t: &mut TableReader<'_>, base: Option<&[Vec2]>) -> Result<Vec<Vec2>> {
    let path = t.path("points");
    let value = t.value("points");
    if let Some(Value::List(items)) = value {
        if items.len() > MAX_WAYPOINTS {
            return Err(Error::Config {
                key: path,
                message: format!(
                    "{} points; at most {MAX_WAYPOINTS} (a path through more is a `samples` \
                     reference)",
                    items.len()
                ),
            });
        }
    }
    match value {
        None => base.map(|b| b.to_vec()).ok_or_else(|| Error::Config {
            key: path,
            message: "required for reference.kind = \"waypoints\" (a list of [x, y], m)".into(),
        }),
        Some(Value::List(items)) => items
            .iter()
            .enumerate()
            .map(|(i, v)| match v {
                Value::List(xy) => match xy.as_slice() {
                    [Value::Number(x), Value::Number(y)] => Ok(Vec2::new(*x, *y)),
                    _ => Err(Error::Config {
                        key: format!("{path}[{i}]"),
                        message: "expected [x, y] (two numbers, m)".into(),
                    }),
                },
                _ => Err(Error::Config {
                    key: format!("{path}[{i}]"),
                    message: "expected [x, y] (two numbers, m)".into(),
                }),
            })
            .collect(),
        Some(_) => Err(Error::Config {
            key: path,
            message: "expected a list of [x, y] points".into(),
        }),
    }
}

fn bounded(name: String, v: f64) -> Result<f64> {
    if v.abs() <= crate::model::params::MAX_PARAM_MAGNITUDE {
        Ok(v)
    } else {
        Err(Error::InvalidParameter {
            name,
            value: v,
            requirement: "finite and at most 1e12 in magnitude",
        })
    }
}

/// Reads the `reference` table over `base`.
pub(crate) fn read_reference(
    t: &mut TableReader<'_>,
    base: &PayloadReference,
    obstacles: &[crate::obstacles::Obstacle],
) -> Result<PayloadReference> {
    let kind = t.text_or("kind", base.position.kind())?;
    let mut sampled_heading = None;
    let position = match kind.as_str() {
        "line_sine" => {
            let b = match &base.position {
                Path::LineSine(l) => *l,
                _ => LineSine::paper(),
            };
            Path::LineSine(read_line_sine(t, b)?)
        }
        "arc" => {
            let b = match &base.position {
                Path::Arc(a) => *a,
                _ => CircularArc {
                    center: Vec2::zeros(),
                    radius: 0.5,
                    start_angle: 0.0,
                    angular_speed: 0.2,
                },
            };
            let center = vec2(t.array_or("center", arr2(&b.center), false)?);
            let radius = t.f64_or("radius", b.radius)?;
            if !(radius > 0.0 && radius <= crate::model::params::MAX_PARAM_MAGNITUDE) {
                return Err(Error::InvalidParameter {
                    name: t.path("radius"),
                    value: radius,
                    requirement: "positive and at most 1e12 (m)",
                });
            }
            let start_angle = bounded(
                t.path("start_angle"),
                t.f64_or("start_angle", b.start_angle)?,
            )?;
            let angular_speed = match (t.opt_f64("angular_speed")?, t.opt_f64("speed")?) {
                (Some(_), Some(_)) => {
                    return Err(Error::Config {
                        key: t.path("speed"),
                        message: "give either `speed` (m/s) or `angular_speed` (rad/s), not both"
                            .into(),
                    })
                }
                (Some(w), None) => bounded(t.path("angular_speed"), w)?,
                (None, Some(v)) => bounded(t.path("speed"), v)? / radius,
                (None, None) => b.angular_speed,
            };
            for (i, c) in center.iter().enumerate() {
                bounded(format!("{}[{i}]", t.path("center")), *c)?;
            }
            Path::Arc(CircularArc {
                center,
                radius,
                start_angle,
                angular_speed,
            })
        }
        "waypoints" => {
            let b = match &base.position {
                Path::Waypoints(w) => Some(w),
                _ => None,
            };
            let points = read_points(t, b.map(|w| w.points.as_slice()))?;
            let speed = t.f64_or("speed", b.map_or(WAYPOINT_SPEED, |w| w.speed))?;
            let accel = t.f64_or("accel", b.map_or(WAYPOINT_ACCEL, |w| w.accel))?;
            let key = t.path("");
            Path::Waypoints(Waypoints::new(
                points,
                speed,
                accel,
                key.trim_end_matches('.'),
            )?)
        }
        "planned" => Path::Waypoints(super::obstacle_keys::read_planned(t, obstacles)?),
        "samples" => {
            let b = match &base.position {
                Path::Samples(s) => Some(s.columns()),
                _ => None,
            };
            let key = t.path("");
            let key = key.trim_end_matches('.');
            let (ts, xs, ys) = match (t.has("t") || t.has("x") || t.has("y"), b) {
                (false, Some((bt, bx, by))) => (bt.to_vec(), bx.to_vec(), by.to_vec()),
                _ => (
                    required_numbers(t, "t", "samples")?,
                    required_numbers(t, "x", "samples")?,
                    required_numbers(t, "y", "samples")?,
                ),
            };
            if let Some(psi) = t.numbers("psi")? {
                check_samples(key, &ts, &[("psi", &psi)])?;
                sampled_heading = Some(Heading::Sampled(CubicSpline::new(
                    &ts,
                    &psi,
                    EndCondition::Natural,
                )));
            } else if let (false, Heading::Sampled(s)) = (t.has("heading"), &base.heading) {
                if s.knots() == ts.as_slice() {
                    sampled_heading = Some(base.heading.clone());
                }
            }
            Path::Samples(Samples::new(&ts, &xs, &ys, key)?)
        }
        other => {
            return Err(Error::Config {
                key: t.path("kind"),
                message: format!(
                    "unknown kind `{other}`; known: line_sine, arc, waypoints, samples, planned"
                ),
            })
        }
    };
    let heading = if let Some(h) = sampled_heading {
        for key in ["heading", "heading_rate", "heading_offset"] {
            if t.has(key) {
                return Err(Error::Config {
                    key: t.path(key),
                    message: "the heading is sampled (`psi`); remove one of the two".into(),
                });
            }
        }
        h
    } else {
        let base_heading = match &base.heading {
            Heading::Sampled(_) => Heading::Rate {
                heading: 0.0,
                rate: 0.0,
            },
            h => h.clone(),
        };
        let tangent = match t.value("heading") {
            None => matches!(base_heading, Heading::Tangent { .. }),
            Some(Value::Text(s)) if s == "tangent" => true,
            Some(Value::Number(_)) => false,
            Some(_) => {
                return Err(Error::Config {
                    key: t.path("heading"),
                    message: "expected a number (rad) or \"tangent\"".into(),
                })
            }
        };
        if tangent {
            if t.has("heading_rate") {
                return Err(Error::Config {
                    key: t.path("heading_rate"),
                    message: "not used with heading = \"tangent\" (use heading_offset)".into(),
                });
            }
            let b = match base_heading {
                Heading::Tangent { offset } => offset,
                _ => 0.0,
            };
            Heading::Tangent {
                offset: bounded(t.path("heading_offset"), t.f64_or("heading_offset", b)?)?,
            }
        } else {
            if t.has("heading_offset") {
                return Err(Error::Config {
                    key: t.path("heading_offset"),
                    message: "only used with heading = \"tangent\"".into(),
                });
            }
            let (h0, r0) = match base_heading {
                Heading::Rate { heading, rate } => (heading, rate),
                _ => (0.0, 0.0),
            };
            let heading = match t.value("heading") {
                Some(Value::Number(h)) => *h,
                _ => h0,
            };
            Heading::Rate {
                heading,
                rate: t.f64_or("heading_rate", r0)?,
            }
        }
    };
    Ok(PayloadReference { position, heading })
}

/// The `reference` table that [`read_reference`] reads back to `r`.
pub(crate) fn reference_value(r: &PayloadReference) -> Value {
    let kind = Value::table().with("kind", r.position.kind());
    let mut v = match &r.position {
        Path::LineSine(l) => {
            let mut v = kind;
            if let Value::Table(e) = line_sine_value(l) {
                for (k, x) in e {
                    v = v.with(&k, x);
                }
            }
            v
        }
        Path::Arc(a) => kind
            .with("center", arr2(&a.center))
            .with("radius", a.radius)
            .with("start_angle", a.start_angle)
            .with("angular_speed", a.angular_speed),
        Path::Waypoints(w) => kind
            .with(
                "points",
                Value::List(w.points.iter().map(|p| arr2(p).into()).collect()),
            )
            .with("speed", w.speed)
            .with("accel", w.accel),
        Path::Samples(s) => {
            let (t, x, y) = s.columns();
            kind.with("t", t.to_vec())
                .with("x", x.to_vec())
                .with("y", y.to_vec())
        }
    };
    v = match &r.heading {
        Heading::Rate { heading, rate } => v.with("heading", *heading).with("heading_rate", *rate),
        Heading::Tangent { offset } => v.with("heading", "tangent").with("heading_offset", *offset),
        Heading::Sampled(s) => v.with("psi", s.values().to_vec()),
    };
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    fn with_reference(r: Value) -> Result<Scenario> {
        Scenario::from_value(&Value::table().with("reference", r))
    }

    fn err_key(r: Value) -> String {
        match with_reference(r) {
            Err(Error::Config { key, .. }) => key,
            Err(Error::InvalidParameter { name, .. }) => name,
            other => panic!("expected a config error, got {other:?}"),
        }
    }

    fn pts(p: &[[f64; 2]]) -> Value {
        Value::List(p.iter().map(|&xy| xy.into()).collect())
    }

    #[test]
    fn every_kind_reads_and_writes_back_to_the_same_reference() {
        let t = vec![0.0, 1.0, 2.5, 4.0];
        let kinds = [
            Value::table()
                .with("phase", vec![0.1, 0.4])
                .with("heading", "tangent"),
            Value::table()
                .with("kind", "arc")
                .with("center", [0.5, 0.0])
                .with("radius", 0.4)
                .with("speed", 0.1),
            Value::table()
                .with("kind", "waypoints")
                .with("points", pts(&[[0.5, 0.0], [1.0, 0.0], [1.0, 0.5]]))
                .with("speed", 0.2)
                .with("heading_rate", 0.1),
            Value::table()
                .with("kind", "samples")
                .with("t", t.clone())
                .with("x", vec![0.5, 0.6, 0.7, 0.9])
                .with("y", vec![0.0, 0.1, 0.0, -0.1])
                .with("psi", vec![0.0, 0.1, 0.2, 0.1]),
        ];
        for r in kinds {
            let s = with_reference(r.clone()).unwrap();
            let back = Scenario::from_value(&s.to_value()).unwrap();
            assert_eq!(back.reference, s.reference, "{r:?}");
            assert_eq!(back.to_value(), s.to_value());
        }
        // the paper's reference keeps one phase number and its heading keys
        let v = Scenario::paper_case1().to_value();
        let r = v.get("reference").unwrap();
        assert_eq!(r.get("phase"), Some(&Value::Number(0.0)));
        assert_eq!(r.get("kind"), Some(&Value::Text("line_sine".into())));
        let s = with_reference(Value::table().with("phase", 0.0)).unwrap();
        assert_eq!(s.reference, Scenario::paper_case1().reference);
    }

    #[test]
    fn keys_of_another_kind_and_bad_values_are_named() {
        let arc = || Value::table().with("kind", "arc");
        assert_eq!(err_key(arc().with("omega", 1.0)), "reference.omega");
        assert_eq!(err_key(arc().with("radius", 0.0)), "reference.radius");
        assert_eq!(err_key(arc().with("radius", f64::NAN)), "reference.radius");
        assert_eq!(
            err_key(arc().with("speed", 0.1).with("angular_speed", 0.1)),
            "reference.speed"
        );
        assert_eq!(
            err_key(Value::table().with("kind", "spiral")),
            "reference.kind"
        );
        let wp = |p: &[[f64; 2]]| {
            Value::table()
                .with("kind", "waypoints")
                .with("points", pts(p))
        };
        assert_eq!(
            err_key(Value::table().with("kind", "waypoints")),
            "reference.points"
        );
        assert_eq!(err_key(wp(&[[0.0, 0.0]])), "reference.points");
        assert_eq!(
            err_key(wp(&[[0.0, 0.0], [0.0, 0.0]])),
            "reference.points[1]"
        );
        assert_eq!(
            err_key(wp(&[[0.0, 0.0], [f64::INFINITY, 0.0]])),
            "reference.points"
        );
        assert_eq!(
            err_key(wp(&[[0.0, 0.0], [1.0, 0.0]]).with("speed", -1.0)),
            "reference.speed"
        );
        assert_eq!(
            err_key(wp(&[[0.0, 0.0], [1.0, 0.0]]).with("accel", 0.0)),
            "reference.accel"
        );
        assert_eq!(
            err_key(wp(&[[0.0, 0.0], [1.0, 0.0]]).with("origin", [0.0, 0.0])),
            "reference.origin"
        );
        // more points than MAX_WAYPOINTS are refused before the path is built (10^5 points
        // once held the process, Ctrl-C included, for 11 s)
        let many: Vec<[f64; 2]> = (0..=MAX_WAYPOINTS)
            .map(|i| [0.5 + 1e-3 * i as f64, 0.0])
            .collect();
        match with_reference(wp(&many)) {
            Err(Error::Config { key, message }) => {
                assert_eq!(key, "reference.points");
                assert!(
                    message.starts_with("10001 points; at most 10000"),
                    "{message}"
                );
            }
            other => panic!("expected a config error, got {other:?}"),
        }
        let samples = |t: Vec<f64>, x: Vec<f64>| {
            Value::table()
                .with("kind", "samples")
                .with("t", t)
                .with("x", x)
                .with("y", vec![0.0; 3])
        };
        assert_eq!(
            err_key(samples(vec![0.0, 1.0, 1.0], vec![0.0; 3])),
            "reference.t[2]"
        );
        assert_eq!(
            err_key(samples(vec![0.0, 1.0, 2.0], vec![0.0; 2])),
            "reference.x"
        );
        assert_eq!(
            err_key(samples(vec![0.0, 1.0, 2.0], vec![0.0, f64::NAN, 0.0])),
            "reference.x[1]"
        );
        assert_eq!(err_key(samples(vec![0.0], vec![0.0])), "reference.t");
        assert_eq!(
            err_key(
                samples(vec![0.0, 1.0, 2.0], vec![0.0; 3])
                    .with("psi", vec![0.0; 3])
                    .with("heading", 1.0)
            ),
            "reference.heading"
        );
        assert_eq!(
            err_key(Value::table().with("heading_offset", 1.0)),
            "reference.heading_offset"
        );
        assert_eq!(
            err_key(Value::table().with("heading", "along")),
            "reference.heading"
        );
        assert_eq!(
            err_key(Value::table().with("phase", vec![0.0, 1.0, 2.0])),
            "reference.phase"
        );
    }
}
