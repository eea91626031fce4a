//! Obstacles in the plane: circles and convex polygons, fixed or translating at a constant
//! velocity, and the signed distance of a point or a disc footprint to them with its gradient.
//!
//! An obstacle's shape is given at `t = 0`; at time `t` it is translated by `velocity * t`. The
//! signed distance `d(p, t)` of a point `p` is positive outside, negative inside, and its
//! gradient `n = grad_p d` is the unit vector pointing away from the obstacle (outside: from the
//! nearest boundary point to `p`; inside a polygon: the outward normal of the nearest edge). A
//! disc of radius `r` centred at `p` has the distance `d(p, t) - r` with the same gradient.
//!
//! A leaf module (it imports only [`crate::math`] and [`crate::error`]): the scenario reads
//! obstacles, the loop's proximity sensor (`sim/surroundings.rs`) measures them, the planner
//! inflates them.

use crate::error::{Error, Result};
use crate::math::Vec2;

/// The most vertices one polygon may have.
pub const MAX_POLYGON_POINTS: usize = 64;

/// The most obstacles one scenario may have.
pub const MAX_OBSTACLES: usize = 1_000;

/// The shape of an obstacle at `t = 0`, world frame, m.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A disc.
    Circle { center: Vec2, radius: f64 },
    /// A convex polygon, vertices counter-clockwise (a clockwise list is reversed when read).
    Polygon { points: Vec<Vec2> },
}

/// One obstacle: a shape translating at a constant velocity (zero: fixed).
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacle {
    pub shape: Shape,
    /// m/s.
    pub velocity: Vec2,
}

/// The signed distance of a point to an obstacle and its gradient.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Distance {
    /// m; negative inside.
    pub distance: f64,
    /// `grad_p d`, a unit vector pointing away from the obstacle.
    pub normal: Vec2,
}

impl Obstacle {
    /// A fixed circle.
    pub fn circle(center: Vec2, radius: f64) -> Self {
        Obstacle {
            shape: Shape::Circle { center, radius },
            velocity: Vec2::zeros(),
        }
    }

    /// A fixed convex polygon (vertices in either order; validated by [`validate`](Self::validate)).
    pub fn polygon(points: Vec<Vec2>) -> Self {
        Obstacle {
            shape: Shape::Polygon { points },
            velocity: Vec2::zeros(),
        }
    }

    /// The same obstacle moving at `velocity`.
    pub fn moving(mut self, velocity: Vec2) -> Self {
        self.velocity = velocity;
        self
    }

    /// Checks the obstacle and puts a polygon's vertices counter-clockwise. `key` names it in
    /// errors (`obstacles[2]`): radius positive and finite; a polygon has 3 to
    /// [`MAX_POLYGON_POINTS`] finite vertices, no two coincident, strictly convex.
    pub fn validate(&mut self, key: &str) -> Result<()> {
        crate::error::check_finite(&format!("{key}.velocity"), self.velocity.iter())?;
        match &mut self.shape {
            Shape::Circle { center, radius } => {
                crate::error::check_finite(&format!("{key}.center"), center.iter())?;
                if !(*radius > 0.0 && radius.is_finite()) {
                    return Err(Error::InvalidParameter {
                        name: format!("{key}.radius"),
                        value: *radius,
                        requirement: "positive and finite",
                    });
                }
            }
            Shape::Polygon { points } => normalize_polygon(key, points)?,
        }
        Ok(())
    }

    /// The shape's offset at time `t`: `velocity * t`.
    #[inline]
    fn shift(&self, t: f64) -> Vec2 {
        self.velocity * t
    }

    /// Signed distance of the point `p` at time `t`, and its gradient.
    pub fn distance(&self, p: &Vec2, t: f64) -> Distance {
        // the obstacle at t is the shape at 0 shifted: measure p shifted back
        let p = p - self.shift(t);
        match &self.shape {
            Shape::Circle { center, radius } => {
                let r = p - center;
                let n = r.norm();
                let normal = if n > 0.0 { r / n } else { Vec2::new(1.0, 0.0) };
                Distance {
                    distance: n - radius,
                    normal,
                }
            }
            Shape::Polygon { points } => polygon_distance(points, &p),
        }
    }

    /// Signed distance of a disc of radius `r` centred at `p` (negative: overlapping).
    #[inline]
    pub fn disc_distance(&self, p: &Vec2, r: f64, t: f64) -> Distance {
        let d = self.distance(p, t);
        Distance {
            distance: d.distance - r,
            normal: d.normal,
        }
    }

    /// The smallest disc `(center, radius)` holding the shape at time `t` (a polygon's: about
    /// its vertex centroid).
    pub fn bounding_circle(&self, t: f64) -> (Vec2, f64) {
        let s = self.shift(t);
        match &self.shape {
            Shape::Circle { center, radius } => (center + s, *radius),
            Shape::Polygon { points } => {
                let c = points.iter().sum::<Vec2>() / points.len() as f64;
                let r = points.iter().map(|p| (p - c).norm()).fold(0.0, f64::max);
                (c + s, r)
            }
        }
    }
}

/// Signed distance of `p` to the convex counter-clockwise polygon `points`.
fn polygon_distance(points: &[Vec2], p: &Vec2) -> Distance {
    let n = points.len();
    // inside: the largest signed distance to an edge's line (all negative); outside: the
    // nearest point of the boundary
    let mut max_line = f64::NEG_INFINITY;
    let mut max_normal = Vec2::new(1.0, 0.0);
    let mut best = f64::INFINITY;
    let mut best_vec = Vec2::new(1.0, 0.0);
    for k in 0..n {
        let a = points[k];
        let b = points[(k + 1) % n];
        let e = b - a;
        let len = e.norm();
        let outward = Vec2::new(e.y, -e.x) / len;
        let line = outward.dot(&(p - a));
        if line > max_line {
            max_line = line;
            max_normal = outward;
        }
        let s = ((p - a).dot(&e) / (len * len)).clamp(0.0, 1.0);
        let r = p - (a + e * s);
        let d = r.norm();
        if d < best {
            best = d;
            best_vec = r;
        }
    }
    if max_line <= 0.0 {
        Distance {
            distance: max_line,
            normal: max_normal,
        }
    } else {
        Distance {
            distance: best,
            normal: if best > 0.0 {
                best_vec / best
            } else {
                max_normal
            },
        }
    }
}

/// Checks a polygon and puts it counter-clockwise.
fn normalize_polygon(key: &str, points: &mut [Vec2]) -> Result<()> {
    let n = points.len();
    let pk = format!("{key}.points");
    if !(3..=MAX_POLYGON_POINTS).contains(&n) {
        return Err(Error::Config {
            key: pk,
            message: format!("a polygon needs 3 to {MAX_POLYGON_POINTS} points, got {n}"),
        });
    }
    crate::error::check_finite(&pk, points.iter().flat_map(|p| p.iter()))?;
    let area2: f64 = (0..n)
        .map(|k| {
            let (a, b) = (points[k], points[(k + 1) % n]);
            a.x * b.y - a.y * b.x
        })
        .sum();
    let reversed = area2 < 0.0;
    if reversed {
        points.reverse();
    }
    // errors name a point by its index in the list as given
    let given = |j: usize| if reversed { n - 1 - j } else { j };
    let scale = points.iter().map(|p| p.norm()).fold(1.0, f64::max);
    for k in 0..n {
        let (a, b, c) = (points[k], points[(k + 1) % n], points[(k + 2) % n]);
        if (b - a).norm() <= 1e-12 * scale {
            let (i, j) = (given(k), given((k + 1) % n));
            return Err(Error::Config {
                key: pk,
                message: format!("points {} and {} coincide", i.min(j), i.max(j)),
            });
        }
        let (u, v) = (b - a, c - b);
        let cross = u.x * v.y - u.y * v.x;
        if cross <= 1e-12 * u.norm() * v.norm() {
            return Err(Error::Config {
                key: pk,
                message: format!(
                    "the polygon is not strictly convex at point {} (give the vertices of a \
                     convex polygon in order, no three collinear)",
                    given((k + 1) % n)
                ),
            });
        }
    }
    // a strictly convex vertex order turns once: the turning angles sum to 2 pi
    let turning: f64 = (0..n)
        .map(|k| {
            let (a, b, c) = (points[k], points[(k + 1) % n], points[(k + 2) % n]);
            let (u, v) = (b - a, c - b);
            (u.x * v.y - u.y * v.x).atan2(u.dot(&v))
        })
        .sum();
    if (turning - std::f64::consts::TAU).abs() > 1e-6 {
        return Err(Error::Config {
            key: pk,
            message: "the polygon's edges cross (its vertices wind more than once)".into(),
        });
    }
    Ok(())
}

/// The nearest obstacle to the disc of radius `r` at `p` at time `t` (its index and distance),
/// or `None` without obstacles.
pub fn nearest(obstacles: &[Obstacle], p: &Vec2, r: f64, t: f64) -> Option<(usize, Distance)> {
    obstacles
        .iter()
        .map(|o| o.disc_distance(p, r, t))
        .enumerate()
        .min_by(|a, b| a.1.distance.total_cmp(&b.1.distance))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::Rng;

    fn square() -> Obstacle {
        let mut o = Obstacle::polygon(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 0.0),
        ]);
        o.validate("obstacles[0]").unwrap();
        o
    }

    #[test]
    fn signed_distances_of_circle_and_polygon_are_exact_at_known_points() {
        let c = Obstacle::circle(Vec2::new(1.0, 2.0), 0.5);
        let d = c.distance(&Vec2::new(4.0, 6.0), 0.0);
        assert!((d.distance - 4.5).abs() < 1e-15);
        assert!((d.normal - Vec2::new(0.6, 0.8)).norm() < 1e-15);
        let s = square(); // given clockwise: reversed to counter-clockwise
        let cases = [
            (Vec2::new(0.5, 0.5), -0.5),
            (Vec2::new(0.5, 0.9), -0.1),
            (Vec2::new(2.0, 0.5), 1.0),
            (Vec2::new(4.0, 5.0), 5.0), // the corner (1, 1): a 3-4-5 triangle
        ];
        for (p, want) in cases {
            let d = s.distance(&p, 0.0);
            assert!((d.distance - want).abs() < 1e-14, "{p}: {d:?}");
        }
        // a moving obstacle is the shape shifted by v t
        let m = Obstacle::circle(Vec2::zeros(), 1.0).moving(Vec2::new(1.0, 0.0));
        assert!((m.distance(&Vec2::new(5.0, 0.0), 2.0).distance - 2.0).abs() < 1e-15);
        assert!((m.disc_distance(&Vec2::new(5.0, 0.0), 0.5, 2.0).distance - 1.5).abs() < 1e-15);
    }

    #[test]
    fn the_gradient_matches_finite_differences_on_random_points() {
        let mut rng = Rng::new(7);
        let mut hexagon: Vec<Vec2> = (0..6)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 6.0 + 0.3;
                Vec2::new(2.0 + 1.5 * a.cos(), -1.0 + 0.8 * a.sin())
            })
            .collect();
        normalize_polygon("h", &mut hexagon).unwrap();
        let obstacles = [
            Obstacle::circle(Vec2::new(0.5, 0.2), 0.7).moving(Vec2::new(0.3, -0.1)),
            Obstacle::polygon(hexagon).moving(Vec2::new(-0.2, 0.4)),
            square(),
        ];
        let h = 1e-7;
        let mut worst: f64 = 0.0;
        for _ in 0..2000 {
            let p = Vec2::new(rng.uniform(-3.0, 5.0), rng.uniform(-4.0, 3.0));
            let t = rng.uniform(0.0, 2.0);
            for o in &obstacles {
                let d = o.distance(&p, t);
                let fd = Vec2::new(
                    o.distance(&(p + Vec2::new(h, 0.0)), t).distance
                        - o.distance(&(p - Vec2::new(h, 0.0)), t).distance,
                    o.distance(&(p + Vec2::new(0.0, h)), t).distance
                        - o.distance(&(p - Vec2::new(0.0, h)), t).distance,
                ) / (2.0 * h);
                assert!((d.normal.norm() - 1.0).abs() < 1e-12);
                // away from the medial axis (where the gradient jumps) it is exact
                if (fd.norm() - 1.0).abs() < 1e-4 {
                    worst = worst.max((fd - d.normal).norm());
                    assert!((fd - d.normal).norm() < 1e-4, "{p} {t}: {:?} vs {fd}", d);
                }
            }
        }
        eprintln!("worst gradient error {worst:e}"); // measured: about 1e-8
    }

    #[test]
    fn invalid_obstacles_are_refused_naming_the_key() {
        let mut bad = Obstacle::circle(Vec2::zeros(), 0.0);
        assert!(matches!(bad.validate("obstacles[1]"),
            Err(Error::InvalidParameter { name, .. }) if name == "obstacles[1].radius"));
        let mut nan = Obstacle::circle(Vec2::new(f64::NAN, 0.0), 1.0);
        assert!(matches!(nan.validate("obstacles[0]"),
            Err(Error::NonFinite { quantity }) if quantity == "obstacles[0].center"));
        let polys: [(&[[f64; 2]], &str); 4] = [
            (&[[0.0, 0.0], [1.0, 0.0]], "3 to"),
            (&[[0.0, 0.0], [2.0, 0.0], [1.0, 0.1], [1.0, 2.0]], "convex"),
            (&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 1.0]], "convex"),
            (
                &[[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [1.0, 1.0]],
                "coincide",
            ),
        ];
        for (pts, what) in polys {
            let mut o = Obstacle::polygon(pts.iter().map(|p| Vec2::new(p[0], p[1])).collect());
            match o.validate("obstacles[3]") {
                Err(Error::Config { key, message }) => {
                    assert_eq!(key, "obstacles[3].points");
                    assert!(message.contains(what), "{message}");
                }
                other => panic!("{pts:?}: {other:?}"),
            }
        }
        // the point named is the one of the list as given, in either order
        let dent = [[0.0, 0.0], [2.0, 0.0], [1.0, 0.1], [1.0, 2.0]];
        let same = [[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [1.0, 1.0]];
        for (pts, ccw, cw) in [
            (dent, "convex at point 2 ", "convex at point 1 "),
            (same, "points 0 and 1 coincide", "points 2 and 3 coincide"),
        ] {
            for clockwise in [false, true] {
                let mut p: Vec<_> = pts.iter().map(|p| Vec2::new(p[0], p[1])).collect();
                if clockwise {
                    p.reverse();
                }
                let want = if clockwise { cw } else { ccw };
                let e = Obstacle::polygon(p).validate("o").unwrap_err().to_string();
                assert!(e.contains(want), "clockwise {clockwise}: {e}");
            }
        }
        // a pentagram's vertex order turns every corner the same way but winds twice
        let mut star = Obstacle::polygon(
            (0..5)
                .map(|k| {
                    let a = k as f64 * 2.0 * std::f64::consts::TAU / 5.0;
                    Vec2::new(a.cos(), a.sin())
                })
                .collect(),
        );
        assert!(
            matches!(star.validate("s"), Err(Error::Config { message, .. }) if message.contains("wind"))
        );
    }
}
