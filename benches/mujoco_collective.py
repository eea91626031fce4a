"""A MuJoCo approximation of an nhwmm collective, for the comparison columns of ``bench.py``.

What is built (``collective_mjcf``)
-----------------------------------
For ``n`` agents, one MJCF model in one constraint island:

* a ground plane (gravity on: wheels need normal force for friction);
* per agent, a floating base (free joint, 17.25 kg, yaw inertia 0.297 kg m^2 about its CM) with
  two cylinder wheels (r = 0.0508 m, 0.159 kg, spin inertia 2e-4 kg m^2) on hinge joints about
  the base lateral axis, half track 0.17 m, axle 0.116 m behind the CM, and two frictionless
  caster spheres (front and rear) so the base cannot tip. Wheels touch the ground with
  ``condim=3`` friction contacts: rolling without slipping is only approximated by friction,
  unlike the exact nonholonomic constraints of nhwmm;
* per agent, a planar 2-link arm mounted 0.1 m ahead of the CM: hinge joints about z, link 1
  0.514 m / 2.56 kg, link 2 0.362 m / 1.07 kg (CM and yaw inertia from nhwmm's defaults), an
  end-effector site at the tip of link 2;
* one payload on a free joint (gravity compensated, so only the arms hold it in its plane): the
  2 kg, 0.4 m bar of case I for ``n == 2``, otherwise the ``n`` kg disc of the nhwmm
  ``formation`` preset; each end effector is pinned to its grasp point by an ``equality/connect``
  constraint (site semantics), which closes the kinematic chain;
* one ``motor`` per wheel and arm joint. The controls are constant (``WHEEL_TORQUE`` on every
  wheel, zero on the arms): there is no controller, the model measures simulation cost only.

Options: RK4 integrator, 1 ms time step, default solver (Newton, pyramidal friction cones).

Initial state (``build_collective``): the configuration nhwmm itself starts from for the same
scenario (``preset("case1")`` for two agents, ``preset("formation", n_agents=n)`` otherwise),
taken from the first recorded sample of a one-step nhwmm run; the closure constraints hold at
``t = 0``.

Run as a script (``python benches/mujoco_collective.py [N ...]``) it simulates a few seconds of
each collective and prints stability checks (finite state, end-effector-to-grasp gap, payload
height and base tilt drift).
"""

import argparse

import mujoco
import numpy as np

import nhwmm._core as core

WHEEL_TORQUE = 0.02
"""Constant torque on every wheel motor, N m (drives the collective slowly forward)."""

BASE_MASS = 17.25
BASE_YAW_INERTIA = 0.297
CM_OFFSET = 0.116
WHEEL_RADIUS = 0.0508
HALF_TRACK = 0.17
WHEEL_MASS = 0.159
WHEEL_SPIN_INERTIA = 2.0e-4
WHEEL_DIAM_INERTIA = WHEEL_MASS * WHEEL_RADIUS**2 / 4.0
MOUNT_OFFSET = 0.1
LINK_LENGTH = (0.514, 0.362)
LINK_MASS = (2.56, 1.07)
LINK_COM = (0.257, 0.181)
LINK_YAW_INERTIA = (0.148, 0.0228)
ARM_HEIGHT = 0.2
"""Height of the arm (and payload) plane above the wheel axle, m."""
CASTER_RADIUS = 0.025
CASTER_X = (0.2, -0.3)
"""Caster sphere positions along the base axis, m from the CM."""


def _scenario(n):
    """The nhwmm scenario whose geometry and initial state the MuJoCo model copies."""
    return core.preset("case1") if n == 2 else core.preset("formation", n_agents=n)


def _initial_state(cfg):
    """(grasps (n, 2), payload pose (3,), q (n, 7)) at t = 0 of nhwmm's run of ``cfg``."""
    cfg = dict(cfg, duration=cfg["dt"], record_every=10**9)
    run = core.simulate(cfg)
    return run["meta"]["grasps"], run["signals"]["payload_pose"][0], run["signals"]["q"][0]


def _payload_inertia(cfg, grasps, n):
    """Diagonal payload inertia: thin bar along y (case I) or disc, yaw inertia from nhwmm."""
    yaw = cfg["payload"]["inertia"]
    if n == 2:
        return (yaw, 1.0e-4, yaw)
    return (yaw / 2.0, yaw / 2.0, yaw)


def _agent_xml(i, q):
    """MJCF of agent ``i``'s base, wheels and arm, placed at base pose ``q[:3]``."""
    x, y, phi = q[0], q[1], q[2]
    z = WHEEL_RADIUS
    caster_z = CASTER_RADIUS - WHEEL_RADIUS
    casters = "\n".join(
        f'      <geom name="caster{k}_{i}" class="caster" pos="{cx} 0 {caster_z}"/>'
        for k, cx in enumerate(CASTER_X)
    )
    wheels = "\n".join(
        f"""      <body name="wheel_{side}_{i}" pos="{-CM_OFFSET} {sign * HALF_TRACK} 0">
        <joint name="wheel_{side}_{i}" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="{WHEEL_MASS}"
                  diaginertia="{WHEEL_DIAM_INERTIA} {WHEEL_SPIN_INERTIA} {WHEEL_DIAM_INERTIA}"/>
        <geom class="wheel"/>
      </body>"""
        for side, sign in (("R", -1.0), ("L", 1.0))
    )
    (l1, l2), (m1, m2), (c1, c2), (j1, j2) = LINK_LENGTH, LINK_MASS, LINK_COM, LINK_YAW_INERTIA
    return f"""    <body name="base_{i}" pos="{x} {y} {z}" euler="0 0 {phi}">
      <freejoint name="base_{i}"/>
      <inertial pos="0 0 0" mass="{BASE_MASS}"
                diaginertia="{BASE_YAW_INERTIA / 2} {BASE_YAW_INERTIA / 2} {BASE_YAW_INERTIA}"/>
      <geom class="visual" type="box" pos="-0.05 0 0.06" size="0.25 0.15 0.04"/>
{casters}
{wheels}
      <body name="link1_{i}" pos="{MOUNT_OFFSET} 0 {ARM_HEIGHT}">
        <joint name="arm1_{i}" type="hinge" axis="0 0 1"/>
        <inertial pos="{c1} 0 0" mass="{m1}" diaginertia="{j1} {j1} {j1}"/>
        <geom class="visual" type="capsule" fromto="0 0 0 {l1} 0 0" size="0.02"/>
        <body name="link2_{i}" pos="{l1} 0 0">
          <joint name="arm2_{i}" type="hinge" axis="0 0 1"/>
          <inertial pos="{c2} 0 0" mass="{m2}" diaginertia="{j2} {j2} {j2}"/>
          <geom class="visual" type="capsule" fromto="0 0 0 {l2} 0 0" size="0.015"/>
          <site name="ee_{i}" pos="{l2} 0 0"/>
        </body>
      </body>
    </body>"""


def collective_mjcf(n):
    """The MJCF string of the ``n``-agent collective and its initial ``qpos``."""
    cfg = _scenario(n)
    grasps, pose, q = _initial_state(cfg)
    px, py, psi = pose
    ixx, iyy, izz = _payload_inertia(cfg, grasps, n)
    mass = cfg["payload"]["mass"]
    z = WHEEL_RADIUS + ARM_HEIGHT
    agents = "\n".join(_agent_xml(i, q[i]) for i in range(n))
    grasp_sites = "\n".join(
        f'      <site name="grasp_{i}" pos="{g[0]} {g[1]} 0"/>' for i, g in enumerate(grasps)
    )
    connects = "\n".join(f'    <connect site1="grasp_{i}" site2="ee_{i}"/>' for i in range(n))
    motors = "\n".join(
        f'    <motor joint="{name}_{i}" gear="1"/>'
        for i in range(n)
        for name in ("wheel_R", "wheel_L", "arm1", "arm2")
    )
    xml = f"""<mujoco model="nhwmm_collective_{n}">
  <option timestep="0.001" integrator="RK4"/>
  <default>
    <geom contype="0" conaffinity="0"/>
    <default class="visual"><geom density="0"/></default>
    <default class="wheel">
      <geom type="cylinder" size="{WHEEL_RADIUS} 0.01" zaxis="0 1 0" contype="2"
            conaffinity="1" condim="3" friction="1 0.005 0.0001" density="0"/>
    </default>
    <default class="caster">
      <geom type="sphere" size="{CASTER_RADIUS}" contype="2" conaffinity="1" condim="1"
            priority="1" density="0"/>
    </default>
  </default>
  <worldbody>
    <geom name="ground" type="plane" size="0 0 1" contype="1" conaffinity="2"/>
{agents}
    <body name="payload" pos="{px} {py} {z}" euler="0 0 {psi}" gravcomp="1">
      <freejoint name="payload"/>
      <inertial pos="0 0 0" mass="{mass}" diaginertia="{ixx} {iyy} {izz}"/>
{grasp_sites}
    </body>
  </worldbody>
  <equality>
{connects}
  </equality>
  <actuator>
{motors}
  </actuator>
</mujoco>
"""
    return xml, q


def build_collective(n):
    """Compiled ``(model, data)`` of the ``n``-agent collective at its initial state, with the
    constant controls applied."""
    xml, q = collective_mjcf(n)
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    reset(model, data, q)
    return model, data


def initial_qpos(model, q):
    """``qpos`` of ``model`` with nhwmm's arm angles ``q[:, 5:7]`` (bases and payload keep the
    poses compiled into the model)."""
    qpos = model.qpos0.copy()
    for i, (theta1, theta2) in enumerate(q[:, 5:7]):
        for name, theta in ((f"arm1_{i}", theta1), (f"arm2_{i}", theta2)):
            qpos[model.joint(name).qposadr[0]] = theta
    return qpos


def reset(model, data, q):
    """Reset ``data`` to the initial state (nhwmm's configuration ``q``, at rest) and controls."""
    mujoco.mj_resetData(model, data)
    data.qpos[:] = initial_qpos(model, q)
    n = len(q)
    data.ctrl[:] = np.tile([WHEEL_TORQUE, WHEEL_TORQUE, 0.0, 0.0], n)
    mujoco.mj_forward(model, data)


def closure_gap(model, data, n):
    """Largest end-effector-to-grasp distance over the agents, m."""
    return max(
        float(np.linalg.norm(data.site(f"ee_{i}").xpos - data.site(f"grasp_{i}").xpos))
        for i in range(n)
    )


def base_tilt(data, model, n):
    """Largest base tilt (angle between base z axis and world z) over the agents, rad."""
    return max(
        float(np.arccos(np.clip(data.body(f"base_{i}").xmat[8], -1.0, 1.0))) for i in range(n)
    )


def stability_report(n, seconds):
    """Simulate ``seconds`` of the ``n``-agent collective and return a dict of checks."""
    model, data = build_collective(n)
    z0 = data.body("payload").xpos[2]
    payload_x0 = data.body("payload").xpos[0]
    gap0 = closure_gap(model, data, n)
    worst_gap = gap0
    worst_tilt = 0.0
    steps = round(seconds / model.opt.timestep)
    for k in range(steps):
        mujoco.mj_step(model, data)
        if k % 100 == 99:
            worst_gap = max(worst_gap, closure_gap(model, data, n))
            worst_tilt = max(worst_tilt, base_tilt(data, model, n))
    return {
        "n": n,
        "nv": model.nv,
        "seconds": steps * model.opt.timestep,
        "finite": bool(np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))),
        "warnings": int(sum(w.number for w in data.warning)),
        "gap0_mm": 1e3 * gap0,
        "max_gap_mm": 1e3 * worst_gap,
        "max_tilt_deg": np.degrees(worst_tilt),
        "payload_dz_mm": 1e3 * (data.body("payload").xpos[2] - z0),
        "payload_dx_m": data.body("payload").xpos[0] - payload_x0,
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("agents", nargs="*", type=int, default=[2, 32], help="collective sizes")
    parser.add_argument("--seconds", type=float, default=3.0, help="simulated time per size")
    args = parser.parse_args()
    for n in args.agents:
        r = stability_report(n, args.seconds)
        print(
            f"N={r['n']:4d} nv={r['nv']:5d} simulated {r['seconds']:.1f} s: "
            f"finite={r['finite']} warnings={r['warnings']} "
            f"EE-grasp gap {r['gap0_mm']:.3f} mm at t=0, max {r['max_gap_mm']:.3f} mm; "
            f"max base tilt {r['max_tilt_deg']:.3f} deg; payload dz {r['payload_dz_mm']:+.3f} mm, "
            f"dx {r['payload_dx_m']:+.3f} m"
        )


if __name__ == "__main__":
    main()
