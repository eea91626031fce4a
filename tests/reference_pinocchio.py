"""Independent Pinocchio reference model of the nhwmm wheeled mobile manipulator.

What it models
--------------
A planar nonholonomic wheeled mobile manipulator moving in the horizontal
plane (no gravity), with generalized coordinates

    q = [x, y, phi, theta_R, theta_L, theta_1, theta_2]

* ``(x, y)`` is the world position of the base centre of mass (CM) and ``phi``
  the base heading. The base has mass ``base_mass`` and yaw inertia
  ``base_inertia`` about its CM.
* The wheel axle centre lies ``cm_offset`` behind the CM; the right/left wheel
  centres are at base-frame ``(-cm_offset, -/+half_track, 0)``. Each wheel has
  mass ``wheel_mass`` and inertia ``diag(wheel_diam_inertia,
  wheel_spin_inertia, wheel_diam_inertia)`` in its own frame, whose ``y`` axis
  is the spin axis (the base lateral axis). ``theta_R``, ``theta_L`` are
  revolute joints about that axis, positive for forward rolling.
* A 2-link planar arm with vertical joint axes: joint 1 at base-frame
  ``(mount_offset, 0, 0)``, ``theta_1`` relative to the heading; joint 2 at the
  end of link 1, ``theta_2`` relative to link 1. Link ``i`` has length
  ``link{i}_length``, mass ``link{i}_mass``, CM at ``link{i}_com`` along the link
  and yaw inertia ``link{i}_inertia`` about its CM. The end effector (EE) is the
  end of link 2.

How
---
The kinematic tree is built joint by joint so that Pinocchio's configuration
and velocity vectors are exactly ``q`` and ``qdot`` (``nq == nv == 7``):
``JointModelPX`` (x) -> ``JointModelPY`` (y) -> ``JointModelRZ`` (phi, carries
the base) -> two ``JointModelRY`` wheel joints (right, then left) and the arm
chain ``JointModelRZ`` (theta_1) -> ``JointModelRZ`` (theta_2). The prismatic
joints carry no mass. An operational frame ``"ee"`` sits at the end of link 2.

The mass matrix comes from CRBA (symmetrized), the bias forces from
``nonLinearEffects`` with zero gravity, i.e. ``C(q, qdot) qdot``. The unknown
out-of-plane inertia components (roll/pitch moments and all products of
inertia of the base and links, and the CM heights) are set to physically
consistent values; they cannot influence ``M`` or ``V`` for this planar
mechanism, which ``build_model(..., out_of_plane_rng=rng)`` lets a test verify
by randomizing them.

``wheel_radius`` enters only the rolling constraint (see
``contact_point_velocities``); ``lookahead`` is carried for completeness of the
parameter set and is not used here. This module does not import nhwmm.
"""

import numpy as np
import pinocchio as pin

DEFAULT_PARAMS = {
    "base_mass": 17.25,
    "base_inertia": 0.297,
    "cm_offset": 0.116,
    "wheel_radius": 0.0508,
    "half_track": 0.17,
    "wheel_mass": 0.159,
    "wheel_spin_inertia": 2.0e-4,
    "wheel_diam_inertia": 0.159 * 0.0508**2 / 4.0,  # thin disc about a diameter, m r^2 / 4
    "mount_offset": 0.1,
    "lookahead": 0.1,
    "link1_length": 0.514,
    "link1_mass": 2.56,
    "link1_inertia": 0.148,
    "link1_com": 0.257,
    "link2_length": 0.362,
    "link2_mass": 1.07,
    "link2_inertia": 0.0228,
    "link2_com": 0.181,
}

JOINT_NAMES = ("base_x", "base_y", "base_yaw", "wheel_R", "wheel_L", "arm_1", "arm_2")
EE_FRAME = "ee"


def _planar_body_inertia(mass, com_xy, yaw_inertia, rng=None):
    """Spatial inertia of a body whose yaw inertia about its CM is fixed.

    The rotational inertia is built as ``tr(S) I - S`` from a positive
    semi-definite second-moment matrix ``S`` scaled so that
    ``S_xx + S_yy = yaw_inertia``; this is always physically consistent
    (positive, triangle inequalities hold) and has ``I_zz = yaw_inertia``.
    Without ``rng`` ``S = yaw_inertia / 2 * I3`` (so ``I = yaw_inertia * I3``)
    and the CM lies in the joint plane; with ``rng`` ``S`` is a random PSD
    matrix (all products of inertia non-zero) and the CM gets a random height.
    """
    if rng is None:
        second_moment = 0.5 * yaw_inertia * np.eye(3)
        com_z = 0.0
    else:
        a = rng.normal(size=(3, 3))
        second_moment = a @ a.T
        second_moment *= yaw_inertia / (second_moment[0, 0] + second_moment[1, 1])
        com_z = rng.uniform(-0.5, 0.5)
    rotational = np.trace(second_moment) * np.eye(3) - second_moment
    com = np.array([com_xy[0], com_xy[1], com_z])
    return pin.Inertia(mass, com, rotational)


def build_model(params=None, out_of_plane_rng=None):
    """Build the Pinocchio model and data for ``params``.

    ``params`` is a dict with (a subset of) the keys of ``DEFAULT_PARAMS``;
    missing keys take the default. If ``out_of_plane_rng`` (a
    ``numpy.random.Generator``) is given, the physically irrelevant
    out-of-plane inertia components of the base and both links are randomized.
    Returns ``(model, data)``.
    """
    p = dict(DEFAULT_PARAMS)
    if params is not None:
        unknown = set(params) - set(DEFAULT_PARAMS)
        if unknown:
            raise KeyError(f"unknown parameters: {sorted(unknown)}")
        p.update(params)

    model = pin.Model()
    model.gravity = pin.Motion.Zero()
    identity = pin.SE3.Identity()

    def placement(x, y):
        return pin.SE3(np.eye(3), np.array([x, y, 0.0]))

    jx = model.addJoint(0, pin.JointModelPX(), identity, "base_x")
    jy = model.addJoint(jx, pin.JointModelPY(), identity, "base_y")
    jphi = model.addJoint(jy, pin.JointModelRZ(), identity, "base_yaw")
    model.appendBodyToJoint(
        jphi,
        _planar_body_inertia(p["base_mass"], (0.0, 0.0), p["base_inertia"], out_of_plane_rng),
        identity,
    )

    wheel_inertia = pin.Inertia(
        p["wheel_mass"],
        np.zeros(3),
        np.diag([p["wheel_diam_inertia"], p["wheel_spin_inertia"], p["wheel_diam_inertia"]]),
    )
    for name, side in (("wheel_R", -1.0), ("wheel_L", 1.0)):
        jw = model.addJoint(
            jphi, pin.JointModelRY(), placement(-p["cm_offset"], side * p["half_track"]), name
        )
        model.appendBodyToJoint(jw, wheel_inertia, identity)

    j1 = model.addJoint(jphi, pin.JointModelRZ(), placement(p["mount_offset"], 0.0), "arm_1")
    model.appendBodyToJoint(
        j1,
        _planar_body_inertia(
            p["link1_mass"], (p["link1_com"], 0.0), p["link1_inertia"], out_of_plane_rng
        ),
        identity,
    )
    j2 = model.addJoint(j1, pin.JointModelRZ(), placement(p["link1_length"], 0.0), "arm_2")
    model.appendBodyToJoint(
        j2,
        _planar_body_inertia(
            p["link2_mass"], (p["link2_com"], 0.0), p["link2_inertia"], out_of_plane_rng
        ),
        identity,
    )
    model.addFrame(
        pin.Frame(EE_FRAME, j2, placement(p["link2_length"], 0.0), pin.FrameType.OP_FRAME)
    )

    if model.nq != 7 or model.nv != 7:
        raise RuntimeError(f"expected nq == nv == 7, got nq={model.nq}, nv={model.nv}")
    if tuple(model.names[1:]) != JOINT_NAMES:
        raise RuntimeError(f"unexpected joint order {tuple(model.names[1:])}")
    return model, model.createData()


def mass_matrix(model, data, q):
    """Joint-space mass matrix ``M(q)`` (7x7, symmetric) by CRBA."""
    m = pin.crba(model, data, np.asarray(q, dtype=float)).copy()
    return np.triu(m) + np.triu(m, 1).T


def bias_forces(model, data, q, qdot):
    """Bias forces ``V(q, qdot) = C(q, qdot) qdot`` (7,), gravity being zero."""
    q = np.asarray(q, dtype=float)
    qdot = np.asarray(qdot, dtype=float)
    return pin.nonLinearEffects(model, data, q, qdot).copy()


def kinetic_energy(model, data, q, qdot):
    """Total kinetic energy from Pinocchio's ``computeKineticEnergy``."""
    q = np.asarray(q, dtype=float)
    qdot = np.asarray(qdot, dtype=float)
    return float(pin.computeKineticEnergy(model, data, q, qdot))


def ee_position(model, data, q):
    """World (x, y) position of the end effector (2,)."""
    pin.framesForwardKinematics(model, data, np.asarray(q, dtype=float))
    return data.oMf[model.getFrameId(EE_FRAME)].translation[:2].copy()


def ee_jacobian_q(model, data, q):
    """World-aligned linear Jacobian (2x7) of the EE with respect to ``qdot``."""
    jac = pin.computeFrameJacobian(
        model,
        data,
        np.asarray(q, dtype=float),
        model.getFrameId(EE_FRAME),
        pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
    )
    return jac[:2, :].copy()


def contact_point_velocities(model, data, q, qdot, wheel_radius):
    """World velocity (2x3, rows right/left) of each wheel's material point
    currently touching the ground, i.e. ``v_centre + omega x (-r e_z)``.

    Both rows vanish exactly when ``qdot`` satisfies rolling without slipping.
    """
    pin.forwardKinematics(model, data, np.asarray(q, dtype=float), np.asarray(qdot, dtype=float))
    contact_offset = np.array([0.0, 0.0, -wheel_radius])
    rows = []
    for name in ("wheel_R", "wheel_L"):
        twist = pin.getVelocity(
            model, data, model.getJointId(name), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        rows.append(twist.linear + np.cross(twist.angular, contact_offset))
    return np.array(rows)
