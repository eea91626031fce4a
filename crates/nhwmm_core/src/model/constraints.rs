//! The Pfaffian constraints `A(q) qdot = 0` of eq. (10) and their null-space basis S(q).
//!
//! Rows of A: no side slip of the axle centre, right wheel rolls, left wheel rolls:
//!
//! ```text
//! -sin(phi) xdot + cos(phi) ydot - d phidot                 = 0
//! -cos(phi) xdot - sin(phi) ydot - b phidot + r thetadot_R  = 0
//! -cos(phi) xdot - sin(phi) ydot + b phidot + r thetadot_L  = 0
//! ```
//! S(q) (7 x 4) spans the feasible velocities: `qdot = S(q) nu`, `A S = 0`, and the rows of the
//! four actuated coordinates form the identity, so `S^T E = I_4`.
//!
//! The two rolling rows give `r thetadot_R = v + b omega` and `r thetadot_L = v - b omega`, with
//! `v` the axle-centre speed along the heading and `omega = phidot`: the wheel-to-unicycle map
//! [`UnicycleMap`], which S(q), the kinematics and the plant's sensors all use.

use crate::lanes::Real;
use crate::math::{unit, Basis, Pfaffian, Q, V4};
use crate::model::WmmParams;

/// The wheel-to-unicycle map of the rolling constraints (eq. 10, rows 2 and 3):
///
/// ```text
/// v     = (r/2)    (thetadot_R + thetadot_L)    (axle-centre speed, m/s)
/// omega = (r/(2b)) (thetadot_R - thetadot_L)    (yaw rate phidot, rad/s)
/// ```
/// Its two coefficients, computed once as `r/2` and then `(r/2) / b`: every user (S(q), the
/// kinematics, the plant) shares these exact floating-point operations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnicycleMap<T = f64> {
    /// r / 2, m.
    pub half_radius: T,
    /// r / (2 b), dimensionless (rad per rad of wheel rate difference).
    pub yaw_gain: T,
}

impl<T: Real> UnicycleMap<T> {
    #[inline(always)]
    pub fn new(p: &WmmParams<T>) -> Self {
        let half_radius = T::splat(0.5) * p.wheel_radius;
        Self {
            half_radius,
            yaw_gain: half_radius / p.half_track,
        }
    }

    /// `v = (r/2) (thetadot_R + thetadot_L)`, m/s.
    #[inline(always)]
    pub fn forward_speed(&self, nu: &V4<T>) -> T {
        self.half_radius * (nu[0] + nu[1])
    }

    /// `omega = (r/(2b)) (thetadot_R - thetadot_L)`, rad/s.
    #[inline(always)]
    pub fn yaw_rate(&self, nu: &V4<T>) -> T {
        self.yaw_gain * (nu[0] - nu[1])
    }
}

/// A(q) of eq. (10), 3 x 7.
pub fn pfaffian(p: &WmmParams, q: &Q) -> Pfaffian {
    let (s, c) = q[2].sin_cos();
    let (d, b, r) = (p.cm_offset, p.half_track, p.wheel_radius);
    #[rustfmt::skip]
    let a = Pfaffian::from_row_slice(&[
        -s,  c, -d, 0.0, 0.0, 0.0, 0.0,
        -c, -s, -b,   r, 0.0, 0.0, 0.0,
        -c, -s,  b, 0.0,   r, 0.0, 0.0,
    ]);
    a
}

/// S(q): `qdot = S nu`. The base CM moves with `v h + d omega n`.
pub fn null_space_basis(p: &WmmParams, q: &Q) -> Basis {
    let h = unit(q[2]);
    basis_columns(p, h.x, h.y)
}

/// Sdot = dS/dphi * phidot.
pub fn null_space_basis_dot(p: &WmmParams, q: &Q, phidot: f64) -> Basis {
    let h = unit(q[2]);
    // dh/dphi = n = (-h_y, h_x), dn/dphi = -h; S is linear in (h, n) for the x, y rows
    let mut sd = basis_columns(p, -h.y, h.x);
    sd.fixed_view_mut::<5, 4>(2, 0).fill(0.0);
    sd * phidot
}

fn basis_columns(p: &WmmParams, hx: f64, hy: f64) -> Basis {
    let UnicycleMap {
        half_radius: half_r,
        yaw_gain: k,
    } = UnicycleMap::new(p);
    let d = p.cm_offset;
    // n = (-hy, hx)
    let (nx, ny) = (-hy, hx);
    let (xr, yr) = (half_r * hx + k * d * nx, half_r * hy + k * d * ny);
    let (xl, yl) = (half_r * hx - k * d * nx, half_r * hy - k * d * ny);
    #[rustfmt::skip]
    let s = Basis::from_row_slice(&[
        xr,  xl,  0.0, 0.0,
        yr,  yl,  0.0, 0.0,
        k,   -k,  0.0, 0.0,
        1.0, 0.0, 0.0, 0.0,
        0.0, 1.0, 0.0, 0.0,
        0.0, 0.0, 1.0, 0.0,
        0.0, 0.0, 0.0, 1.0,
    ]);
    s
}
