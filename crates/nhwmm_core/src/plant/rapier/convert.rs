//! The one place where rapier's math types (glam's `DVec3`, `DQuat` through
//! `rapier3d_f64::math`) meet nhwmm's (nalgebra, planar). Rapier's world is z up; nhwmm's plane
//! is its `(x, y)`.

use crate::math::{Vec2, Vec3};
use rapier3d_f64::math::{Rotation, Vector};

/// A rapier vector from three coordinates.
#[inline]
pub fn vector(x: f64, y: f64, z: f64) -> Vector {
    Vector::new(x, y, z)
}

/// A rapier vector in the plane at height `z`.
#[inline]
pub fn planar_at(p: Vec2, z: f64) -> Vector {
    Vector::new(p.x, p.y, z)
}

/// The horizontal part `(x, y)` of a rapier vector.
#[inline]
pub fn planar(v: Vector) -> Vec2 {
    Vec2::new(v.x, v.y)
}

/// A rapier vector as a nalgebra one.
#[inline]
pub fn to_nalgebra(v: Vector) -> Vec3 {
    Vec3::new(v.x, v.y, v.z)
}

/// A rotation by `angle` about the vertical.
#[inline]
pub fn yaw_rotation(angle: f64) -> Rotation {
    Rotation::from_rotation_z(angle)
}

/// The heading of a body: the angle of its x axis projected on the ground, rad in (-pi, pi].
#[inline]
pub fn heading(r: &Rotation) -> f64 {
    let x = *r * Vector::X;
    x.y.atan2(x.x)
}

/// `r` applied to the unit vector along body axis `axis` (0 x, 1 y, 2 z).
#[inline]
pub fn body_axis(r: &Rotation, axis: usize) -> Vector {
    let e = match axis {
        0 => Vector::X,
        1 => Vector::Y,
        _ => Vector::Z,
    };
    *r * e
}

/// The angle of the rotation `rel` about the unit axis `axis` (its twist, by the swing-twist
/// decomposition), rad in (-pi, pi].
#[inline]
pub fn twist_angle(rel: &Rotation, axis: Vector) -> f64 {
    let v = Vector::new(rel.x, rel.y, rel.z);
    2.0 * v.dot(axis).atan2(rel.w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headings_and_twists_read_back_the_angles_they_were_built_from() {
        for a in [-3.0, -1.2, 0.0, 0.4, 2.9] {
            assert!((heading(&yaw_rotation(a)) - a).abs() < 1e-14);
            let r = Rotation::from_axis_angle(Vector::Y, a);
            let t = twist_angle(&r, Vector::Y);
            assert!((crate::math::wrap_angle(t - a)).abs() < 1e-14, "{a} {t}");
            // a swing about another axis does not change the twist
            let s =
                Rotation::from_axis_angle(Vector::X, 0.3) * Rotation::from_axis_angle(Vector::Z, a);
            assert!(
                (twist_angle(
                    &(Rotation::from_axis_angle(Vector::X, 0.3).inverse() * s),
                    Vector::Z
                ) - a)
                    .abs()
                    < 1e-12
            );
        }
        let p = planar(planar_at(Vec2::new(1.0, -2.0), 3.0));
        assert_eq!(p, Vec2::new(1.0, -2.0));
        assert_eq!(to_nalgebra(vector(1.0, 2.0, 3.0)), Vec3::new(1.0, 2.0, 3.0));
        assert!((body_axis(&yaw_rotation(0.5), 0).y - 0.5f64.sin()).abs() < 1e-15);
    }
}
