//! Payload trajectories: the family of paths the payload reference `x_o^d(t)` of eq. (8) can
//! follow, each evaluated with analytic first and second derivatives (and the third, which the
//! tangent heading needs for its second derivative).
//!
//! - [`Path::LineSine`]: `origin + velocity t + amplitude sin(omega t + phase)` (per-axis phase),
//!   the shape of the paper's case studies ([`LineSine`]).
//! - [`Path::Arc`]: a circular arc `c + r (cos theta, sin theta)`, `theta = theta_0 + omega t`.
//! - [`Path::Waypoints`]: a C2 cubic spline through the points, at rest at the first and last,
//!   time-scaled so that `|v| <= speed` and `|a| <= accel` (construction in [`Waypoints::new`]).
//! - [`Path::Samples`]: natural cubic splines through sampled `(t, x, y)`.
//!
//! The heading ([`Heading`]) is `heading + rate t`, the path's tangent direction plus an offset,
//! or a natural cubic spline through sampled `psi`.

use crate::error::{Error, Result};
use crate::math::Vec2;
use crate::reference::LineSine;
use crate::signals::PointReference;

/// A cubic spline `y(t)` through `(t_i, y_i)` with continuous first and second derivatives,
/// stored by its knot second derivatives `M_i`. On `[t_i, t_i+1]`, with `h = t_i+1 - t_i`,
/// `A = (t_i+1 - t)/h`, `B = 1 - A`:
/// `y = A y_i + B y_i+1 + ((A^3 - A) M_i + (B^3 - B) M_i+1) h^2 / 6`.
/// Outside `[t_0, t_n]` it continues as the straight line tangent at the end knot.
#[derive(Debug, Clone, PartialEq)]
pub struct CubicSpline {
    t: Vec<f64>,
    y: Vec<f64>,
    m: Vec<f64>,
}

/// End conditions of a [`CubicSpline`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EndCondition {
    /// `y'' = 0` at both ends: the straight continuation outside is C2.
    Natural,
    /// `y'` given at the first and last knot.
    Clamped(f64, f64),
}

impl CubicSpline {
    /// The spline through `(t_i, y_i)`; `t` strictly increasing, at least 2 knots (checked by
    /// the callers, which name the keys).
    pub fn new(t: &[f64], y: &[f64], end: EndCondition) -> Self {
        let n = t.len();
        debug_assert!(n >= 2 && y.len() == n);
        // tridiagonal system for M: sub a, diag b, super c, rhs d (Thomas algorithm)
        let (mut a, mut b, mut c, mut d) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let h = |i: usize| t[i + 1] - t[i];
        let slope = |i: usize| (y[i + 1] - y[i]) / h(i);
        match end {
            EndCondition::Natural => {
                b[0] = 1.0;
                b[n - 1] = 1.0;
            }
            EndCondition::Clamped(d0, d1) => {
                b[0] = h(0) / 3.0;
                c[0] = h(0) / 6.0;
                d[0] = slope(0) - d0;
                a[n - 1] = h(n - 2) / 6.0;
                b[n - 1] = h(n - 2) / 3.0;
                d[n - 1] = d1 - slope(n - 2);
            }
        }
        for i in 1..n - 1 {
            a[i] = h(i - 1) / 6.0;
            b[i] = (h(i - 1) + h(i)) / 3.0;
            c[i] = h(i) / 6.0;
            d[i] = slope(i) - slope(i - 1);
        }
        for i in 1..n {
            let w = a[i] / b[i - 1];
            b[i] -= w * c[i - 1];
            d[i] -= w * d[i - 1];
        }
        let mut m = vec![0.0; n];
        m[n - 1] = d[n - 1] / b[n - 1];
        for i in (0..n - 1).rev() {
            m[i] = (d[i] - c[i] * m[i + 1]) / b[i];
        }
        CubicSpline {
            t: t.to_vec(),
            y: y.to_vec(),
            m,
        }
    }

    /// The knot times.
    pub fn knots(&self) -> &[f64] {
        &self.t
    }

    /// The knot values.
    pub fn values(&self) -> &[f64] {
        &self.y
    }

    /// `[y, y', y'', y''']` at `t` (no allocation: a binary search for the segment).
    #[inline]
    pub fn eval(&self, t: f64) -> [f64; 4] {
        let n = self.t.len();
        let (t0, tn) = (self.t[0], self.t[n - 1]);
        if t <= t0 || t >= tn {
            let (i, tk) = if t <= t0 { (0, t0) } else { (n - 1, tn) };
            let v = self.slope_at_knot(i);
            return [self.y[i] + v * (t - tk), v, 0.0, 0.0];
        }
        let i = self.t.partition_point(|&k| k <= t).clamp(1, n - 1) - 1;
        let h = self.t[i + 1] - self.t[i];
        let a = (self.t[i + 1] - t) / h;
        let b = 1.0 - a;
        let (mi, mj) = (self.m[i], self.m[i + 1]);
        let y = a * self.y[i]
            + b * self.y[i + 1]
            + ((a * a * a - a) * mi + (b * b * b - b) * mj) * h * h / 6.0;
        let yd = (self.y[i + 1] - self.y[i]) / h - (3.0 * a * a - 1.0) / 6.0 * h * mi
            + (3.0 * b * b - 1.0) / 6.0 * h * mj;
        [y, yd, a * mi + b * mj, (mj - mi) / h]
    }

    fn slope_at_knot(&self, i: usize) -> f64 {
        let n = self.t.len();
        if i == 0 {
            let h = self.t[1] - self.t[0];
            (self.y[1] - self.y[0]) / h - h * (2.0 * self.m[0] + self.m[1]) / 6.0
        } else {
            let h = self.t[n - 1] - self.t[n - 2];
            (self.y[n - 1] - self.y[n - 2]) / h + h * (self.m[n - 2] + 2.0 * self.m[n - 1]) / 6.0
        }
    }
}

/// A circular arc `c + r (cos theta, sin theta)`, `theta = start_angle + angular_speed t`
/// (counter-clockwise for a positive `angular_speed`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CircularArc {
    /// m
    pub center: Vec2,
    /// m, > 0
    pub radius: f64,
    /// rad
    pub start_angle: f64,
    /// rad/s
    pub angular_speed: f64,
}

impl CircularArc {
    fn eval(&self, t: f64) -> (PointReference, Vec2) {
        let w = self.angular_speed;
        let (s, c) = (self.start_angle + w * t).sin_cos();
        let r = self.radius;
        (
            PointReference {
                position: self.center + Vec2::new(c, s) * r,
                velocity: Vec2::new(-s, c) * (r * w),
                acceleration: Vec2::new(c, s) * (-r * w * w),
            },
            Vec2::new(s, -c) * (r * w * w * w),
        )
    }
}

/// Waypoints joined by a C2 cubic spline, at rest at the first and the last point.
#[derive(Debug, Clone, PartialEq)]
pub struct Waypoints {
    /// The points, m.
    pub points: Vec<Vec2>,
    /// Speed limit, m/s.
    pub speed: f64,
    /// Acceleration limit, m/s^2.
    pub accel: f64,
    x: CubicSpline,
    y: CubicSpline,
}

/// Samples per spline segment when searching the largest speed (|a| is linear on a segment, so
/// its largest value is at a knot; |v| is quadratic and sampled).
const SPEED_SAMPLES: usize = 512;

impl Waypoints {
    /// The construction: the knot of point `i` is first put at `s_i`, the length of the polygon
    /// up to it (so each segment is travelled at about unit speed), and `x(s)`, `y(s)` are the
    /// cubic splines through the points with zero velocity at both ends (C2 everywhere on the
    /// knots). Scaling time by `k` (knots at `k s_i`) divides velocity by `k` and acceleration by
    /// `k^2`, so `k = max(v_max / speed, sqrt(a_max / accel))` meets both limits with one of
    /// them reached. `a` is linear on a segment, so `a_max` is its largest value at a knot;
    /// `v_max` is the largest on 512 samples a segment. The path ends at the last point at
    /// `T = k s_n` and then rests there (its acceleration steps to zero at `T`).
    /// Errors name `{key}.points`, `{key}.speed`, `{key}.accel`.
    pub fn new(points: Vec<Vec2>, speed: f64, accel: f64, key: &str) -> Result<Self> {
        if points.len() < 2 {
            return Err(Error::Config {
                key: format!("{key}.points"),
                message: format!("expected at least 2 points, got {}", points.len()),
            });
        }
        for (name, v) in [("speed", speed), ("accel", accel)] {
            if !(v.is_finite() && v > 0.0 && v <= crate::model::params::MAX_PARAM_MAGNITUDE) {
                return Err(Error::InvalidParameter {
                    name: format!("{key}.{name}"),
                    value: v,
                    requirement: "finite, positive and at most 1e12",
                });
            }
        }
        let mut s = vec![0.0];
        for (i, w) in points.windows(2).enumerate() {
            let p = w[0].iter().chain(w[1].iter());
            if p.clone()
                .any(|v| !(v.abs() <= crate::model::params::MAX_PARAM_MAGNITUDE))
            {
                return Err(Error::Config {
                    key: format!("{key}.points"),
                    message: "points must be finite and at most 1e12 in magnitude".into(),
                });
            }
            let l = (w[1] - w[0]).norm();
            if !(l > 1e-9) {
                return Err(Error::Config {
                    key: format!("{key}.points[{}]", i + 1),
                    message: "repeats the point before it (consecutive points must differ)".into(),
                });
            }
            s.push(s[i] + l);
        }
        let xs: Vec<f64> = points.iter().map(|p| p.x).collect();
        let ys: Vec<f64> = points.iter().map(|p| p.y).collect();
        let build = |knots: &[f64]| {
            (
                CubicSpline::new(knots, &xs, EndCondition::Clamped(0.0, 0.0)),
                CubicSpline::new(knots, &ys, EndCondition::Clamped(0.0, 0.0)),
            )
        };
        let (x, y) = build(&s);
        let (mut v_max, mut a_max) = (0.0f64, 0.0f64);
        for i in 0..s.len() - 1 {
            for j in 0..=SPEED_SAMPLES {
                let tau = s[i] + (s[i + 1] - s[i]) * j as f64 / SPEED_SAMPLES as f64;
                let (ex, ey) = (x.eval(tau), y.eval(tau));
                v_max = v_max.max(ex[1].hypot(ey[1]));
            }
        }
        for i in 0..s.len() - 1 {
            // the second derivative just inside each end of the segment
            let h = s[i + 1] - s[i];
            for tau in [s[i] + 1e-12 * h, s[i + 1] - 1e-12 * h] {
                let (ex, ey) = (x.eval(tau), y.eval(tau));
                a_max = a_max.max(ex[2].hypot(ey[2]));
            }
        }
        let k = (v_max / speed).max((a_max / accel).sqrt());
        let knots: Vec<f64> = s.iter().map(|si| si * k).collect();
        let (x, y) = build(&knots);
        Ok(Waypoints {
            points,
            speed,
            accel,
            x,
            y,
        })
    }

    /// The time the last point is reached, s.
    pub fn duration(&self) -> f64 {
        *self.x.knots().last().unwrap_or(&0.0)
    }

    /// The knot times, s (when the path passes each point).
    pub fn times(&self) -> &[f64] {
        self.x.knots()
    }
}

/// A sampled path: natural cubic splines through `(t_i, x_i)` and `(t_i, y_i)`; outside the
/// sampled times, the straight tangent continuation (C2, the natural ends having `a = 0`).
#[derive(Debug, Clone, PartialEq)]
pub struct Samples {
    x: CubicSpline,
    y: CubicSpline,
}

/// Checks sample times and values (`{key}.t`, `{key}.NAME`): at least 2 samples, equal lengths,
/// finite and at most 1e12, times strictly increasing.
pub fn check_samples(key: &str, t: &[f64], columns: &[(&str, &[f64])]) -> Result<()> {
    if t.len() < 2 {
        return Err(Error::Config {
            key: format!("{key}.t"),
            message: format!("expected at least 2 samples, got {}", t.len()),
        });
    }
    for (name, v) in std::iter::once(("t", t)).chain(columns.iter().copied()) {
        if v.len() != t.len() {
            return Err(Error::Config {
                key: format!("{key}.{name}"),
                message: format!(
                    "expected {} samples (as many as `t`), got {}",
                    t.len(),
                    v.len()
                ),
            });
        }
        if let Some((i, x)) = v
            .iter()
            .enumerate()
            .find(|(_, x)| !(x.abs() <= crate::model::params::MAX_PARAM_MAGNITUDE))
        {
            return Err(Error::Config {
                key: format!("{key}.{name}[{i}]"),
                message: format!(
                    "expected a finite number at most 1e12 in magnitude, got {}",
                    crate::error::float(*x)
                ),
            });
        }
    }
    if let Some(i) = (1..t.len()).find(|&i| !(t[i] > t[i - 1])) {
        return Err(Error::Config {
            key: format!("{key}.t[{i}]"),
            message: format!(
                "sample times must be strictly increasing ({} after {})",
                t[i],
                t[i - 1]
            ),
        });
    }
    Ok(())
}

impl Samples {
    /// Natural splines through the samples; errors name `{key}.t`, `{key}.x`, `{key}.y`.
    pub fn new(t: &[f64], x: &[f64], y: &[f64], key: &str) -> Result<Self> {
        check_samples(key, t, &[("x", x), ("y", y)])?;
        Ok(Samples {
            x: CubicSpline::new(t, x, EndCondition::Natural),
            y: CubicSpline::new(t, y, EndCondition::Natural),
        })
    }

    /// Sample times, x and y.
    pub fn columns(&self) -> (&[f64], &[f64], &[f64]) {
        (self.x.knots(), self.x.values(), self.y.values())
    }
}

/// The payload's position reference, one of the kinds above.
#[derive(Debug, Clone, PartialEq)]
pub enum Path {
    LineSine(LineSine),
    Arc(CircularArc),
    Waypoints(Waypoints),
    Samples(Samples),
}

fn splines_at(x: &CubicSpline, y: &CubicSpline, t: f64) -> (PointReference, Vec2) {
    let (ex, ey) = (x.eval(t), y.eval(t));
    (
        PointReference {
            position: Vec2::new(ex[0], ey[0]),
            velocity: Vec2::new(ex[1], ey[1]),
            acceleration: Vec2::new(ex[2], ey[2]),
        },
        Vec2::new(ex[3], ey[3]),
    )
}

impl Path {
    /// The name of the kind, as in `reference.kind`.
    pub fn kind(&self) -> &'static str {
        match self {
            Path::LineSine(_) => "line_sine",
            Path::Arc(_) => "arc",
            Path::Waypoints(_) => "waypoints",
            Path::Samples(_) => "samples",
        }
    }

    /// Position, velocity and acceleration at `t`.
    #[inline]
    pub fn at(&self, t: f64) -> PointReference {
        match self {
            Path::LineSine(l) => l.at(t),
            other => other.at_with_jerk(t).0,
        }
    }

    /// [`at`](Self::at) and the third derivative (jerk), m/s^3.
    pub fn at_with_jerk(&self, t: f64) -> (PointReference, Vec2) {
        match self {
            Path::LineSine(l) => (l.at(t), l.jerk(t)),
            Path::Arc(a) => a.eval(t),
            Path::Waypoints(w) => splines_at(&w.x, &w.y, t),
            Path::Samples(s) => splines_at(&s.x, &s.y, t),
        }
    }
}

impl Path {
    /// The carrier: the part of the payload's path the bases follow (`crate::base_path`). For
    /// [`Path::LineSine`] it is the line `origin + velocity t`: the sinusoid about it is what the
    /// arms absorb, as in the paper's case studies, where the bases drive straight lines while
    /// the payload weaves. For the other kinds the carrier is the path itself.
    pub fn carrier(&self) -> Path {
        match self {
            Path::LineSine(l) => Path::LineSine(LineSine::line(l.origin, l.velocity)),
            other => other.clone(),
        }
    }

    /// `(origin, velocity)` of a straight line at constant speed (a [`Path::LineSine`] of zero
    /// amplitude), `None` for any other path.
    pub fn as_line(&self) -> Option<(Vec2, Vec2)> {
        match self {
            Path::LineSine(l) if l.amplitude == Vec2::zeros() => Some((l.origin, l.velocity)),
            _ => None,
        }
    }
}

/// Speed below which the tangent direction is undefined (m/s).
const TANGENT_MIN_SPEED: f64 = 1e-9;

/// The payload's heading reference.
#[derive(Debug, Clone, PartialEq)]
pub enum Heading {
    /// `heading + rate t` (rad, rad/s); fixed for `rate = 0`.
    Rate { heading: f64, rate: f64 },
    /// The direction of the path's velocity plus `offset` (rad), in (-pi, pi] + offset:
    /// `psi = atan2(v_y, v_x)`, `psi' = (v x a)/|v|^2`,
    /// `psi'' = (v x j)/|v|^2 - 2 (v x a)(v . a)/|v|^4`. Where the path is at rest
    /// (|v| < 1e-9 m/s) the heading is `offset + atan2(a_y, a_x)` (the limit of the tangent when
    /// starting from rest; `offset` when a = 0 too), its rates zero.
    Tangent { offset: f64 },
    /// A natural cubic spline through sampled headings (rad, not wrapped).
    Sampled(CubicSpline),
}

impl Heading {
    /// `[psi, psi', psi'']` at `t` on `path`.
    #[inline]
    pub fn at(&self, path: &Path, t: f64) -> [f64; 3] {
        match self {
            Heading::Rate { heading, rate } => [heading + rate * t, *rate, 0.0],
            Heading::Sampled(s) => {
                let e = s.eval(t);
                [e[0], e[1], e[2]]
            }
            Heading::Tangent { offset } => {
                let (p, j) = path.at_with_jerk(t);
                let (v, a) = (p.velocity, p.acceleration);
                let v2 = v.norm_squared();
                if v2.sqrt() < TANGENT_MIN_SPEED {
                    let dir = if a == Vec2::zeros() {
                        0.0
                    } else {
                        a.y.atan2(a.x)
                    };
                    return [offset + dir, 0.0, 0.0];
                }
                let cross = |u: Vec2, w: Vec2| u.x * w.y - u.y * w.x;
                let va = cross(v, a);
                [
                    offset + v.y.atan2(v.x),
                    va / v2,
                    cross(v, j) / v2 - 2.0 * va * v.dot(&a) / (v2 * v2),
                ]
            }
        }
    }
}

impl Heading {
    /// The heading's value when it is constant along `path` (a rate of zero, or the tangent of a
    /// straight line at constant speed), else `None`.
    pub fn constant_on(&self, path: &Path) -> Option<f64> {
        match self {
            Heading::Rate { heading, rate } if *rate == 0.0 => Some(*heading),
            Heading::Tangent { .. } if path.as_line().is_some() => Some(self.at(path, 0.0)[0]),
            _ => None,
        }
    }
}

#[cfg(test)]
#[path = "trajectory_tests.rs"]
mod tests;
