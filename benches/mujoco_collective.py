"""A MuJoCo approximation of an nhwmm collective, for the comparison columns of ``bench.py``.

What is built (``collective_mjcf``)
-----------------------------------
For ``n`` agents, one MJCF model forming one constraint island:

* a ground plane (gravity on: the wheels need normal force for friction);
* per agent, a floating base (free joint) with two cylinder wheels on hinge joints about the
  base lateral axis and two frictionless caster spheres (front and rear, ``condim=1`` with
  contact priority) so the base cannot tip. The wheels touch the ground through ``condim=3``
  friction contacts (pyramidal cones, friction 1): rolling without slipping is only
  approximated by soft friction contacts, unlike the exact nonholonomic constraints of nhwmm;
* per agent, a planar 2-link arm: hinge joints about z, an end-effector site at the tip of
  link 2;
* one payload on a free joint (gravity compensated, so it hangs on the arms only through the
  closure constraints): the 2 kg, 0.4 m bar of case I for ``n == 2``, otherwise the ``n`` kg disc
  of nhwmm's ``formation`` preset (yaw inertia from the preset). Each end effector is pinned to
  its grasp point by an ``equality/connect`` constraint (site semantics), which closes the
  kinematic chain;
* one ``motor`` per wheel and arm joint. The controls are constant (``WHEEL_TORQUE`` on every
  wheel, zero on the arms): there is no controller, the model measures simulation cost only.

Masses, inertias and lengths are nhwmm's defaults (``nhwmm._core.WmmParams()``): base 17.25 kg
and yaw inertia 0.297 kg m^2 about its CM, wheel axle 0.116 m behind the CM, wheel radius
0.0508 m, half track 0.17 m, wheels 0.159 kg, arm mounted 0.1 m ahead of the CM, link 1
0.514 m / 2.56 kg, link 2 0.362 m / 1.07 kg (CM positions and yaw inertias likewise). Geometry
that nhwmm does not model (arm height, caster size and positions, wheel width) is made up and
given by the constants below.

Options: RK4 integrator, 1 ms time step; the constraint solver is MuJoCo's default (Newton)
unless changed through ``model.opt.solver`` (see ``SOLVERS``).

Initial state (``reset``): the configuration nhwmm itself starts from for the same scenario
(``preset("case1")`` for two agents, ``preset("formation", n_agents=n)`` otherwise), taken from
the first sample of a one-step nhwmm run, at rest; the closure constraints hold at ``t = 0``.

Run as a script, ``python benches/mujoco_collective.py [N ...] [--seconds S] [--solver NAME]``
simulates ``S`` seconds of each collective and prints stability checks (finite state, MuJoCo
warnings, end-effector-to-grasp gap, base tilt, payload and base displacement).
"""

import argparse

import mujoco
import nhwmm._core as core
import numpy as np

WHEEL_TORQUE = 0.02
"""Constant torque on every wheel motor, N m (rolls the bases slowly forward)."""
ARM_HEIGHT = 0.2
"""Height of the arm and payload plane above the wheel axle, m."""
WHEEL_HALF_WIDTH = 0.01
"""Half width of the wheel cylinders, m."""
CASTER_RADIUS = 0.025
"""Radius of the caster spheres, m."""
CASTER_X = (0.2, -0.3)
"""Caster positions along the base axis, m ahead of the CM."""
SOLVERS = {"Newton": mujoco.mjtSolver.mjSOL_NEWTON, "CG": mujoco.mjtSolver.mjSOL_CG}
"""Constraint solvers by name, for ``model.opt.solver``."""
STATE = mujoco.mjtState.mjSTATE_INTEGRATION
"""The state elements saved and restored by ``settled_state`` / ``restore`` (including the
solver warm start)."""


def _scenario(n):
    """The nhwmm scenario whose geometry and initial state the MuJoCo model copies."""
    return core.preset("case1") if n == 2 else core.preset("formation", n_agents=n)


def _initial_state(cfg):
    """(grasps (n, 2), payload pose (3,), q (n, 7)) at t = 0 of nhwmm's run of ``cfg``."""
    run = core.simulate(dict(cfg, duration=cfg["dt"], record_every=10**9))
    return run["meta"]["grasps"], run["signals"]["payload_pose"][0], run["signals"]["q"][0]


def _agent_xml(i, q, p):
    """MJCF of agent ``i`` (base, wheels, arm) at base pose ``q[:3]``, parameters ``p``."""
    x, y, phi = q[0], q[1], q[2]
    caster_z = CASTER_RADIUS - p["wheel_radius"]
    casters = "\n".join(
        f'      <geom name="caster{k}_{i}" class="caster" pos="{cx} 0 {caster_z}"/>'
        for k, cx in enumerate(CASTER_X)
    )
    wheel_inertia = f"{p['wheel_diam_inertia']} {p['wheel_spin_inertia']} {p['wheel_diam_inertia']}"
    wheels = "\n".join(
        f"""      <body name="wheel_{side}_{i}" pos="{-p["cm_offset"]} {sign * p["half_track"]} 0">
        <joint name="wheel_{side}_{i}" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="{p["wheel_mass"]}" diaginertia="{wheel_inertia}"/>
        <geom class="wheel"/>
      </body>"""
        for side, sign in (("R", -1.0), ("L", 1.0))
    )
    base_roll_pitch = p["base_inertia"] / 2.0
    l1, l2 = p["link1_length"], p["link2_length"]
    j1, j2 = p["link1_inertia"], p["link2_inertia"]
    return f"""    <body name="base_{i}" pos="{x} {y} {p["wheel_radius"]}" euler="0 0 {phi}">
      <freejoint name="base_{i}"/>
      <inertial pos="0 0 0" mass="{p["base_mass"]}"
                diaginertia="{base_roll_pitch} {base_roll_pitch} {p["base_inertia"]}"/>
      <geom class="visual" type="box" pos="-0.05 0 0.06" size="0.25 0.15 0.04"/>
{casters}
{wheels}
      <body name="link1_{i}" pos="{p["mount_offset"]} 0 {ARM_HEIGHT}">
        <joint name="arm1_{i}" type="hinge" axis="0 0 1"/>
        <inertial pos="{p["link1_com"]} 0 0" mass="{p["link1_mass"]}" diaginertia="{j1} {j1} {j1}"/>
        <geom class="visual" type="capsule" fromto="0 0 0 {l1} 0 0" size="0.02"/>
        <body name="link2_{i}" pos="{l1} 0 0">
          <joint name="arm2_{i}" type="hinge" axis="0 0 1"/>
          <inertial pos="{p["link2_com"]} 0 0" mass="{p["link2_mass"]}"
                    diaginertia="{j2} {j2} {j2}"/>
          <geom class="visual" type="capsule" fromto="0 0 0 {l2} 0 0" size="0.015"/>
          <site name="ee_{i}" pos="{l2} 0 0"/>
        </body>
      </body>
    </body>"""


def collective_mjcf(n):
    """The MJCF string of the ``n``-agent collective and nhwmm's initial ``q`` (n, 7)."""
    cfg = _scenario(n)
    grasps, (px, py, psi), q = _initial_state(cfg)
    p = core.WmmParams().to_dict()
    yaw = cfg["payload"]["inertia"]
    payload_inertia = f"{yaw} 1e-4 {yaw}" if n == 2 else f"{yaw / 2} {yaw / 2} {yaw}"
    agents = "\n".join(_agent_xml(i, q[i], p) for i in range(n))
    grasp_sites = "\n".join(
        f'      <site name="grasp_{i}" pos="{g[0]} {g[1]} 0"/>' for i, g in enumerate(grasps)
    )
    connects = "\n".join(f'    <connect site1="grasp_{i}" site2="ee_{i}"/>' for i in range(n))
    motors = "\n".join(
        f'    <motor joint="{joint}_{i}" gear="1"/>'
        for i in range(n)
        for joint in ("wheel_R", "wheel_L", "arm1", "arm2")
    )
    xml = f"""<mujoco model="nhwmm_collective_{n}">
  <option timestep="{cfg["dt"]}" integrator="RK4"/>
  <default>
    <geom contype="0" conaffinity="0"/>
    <default class="visual"><geom density="0"/></default>
    <default class="wheel">
      <geom type="cylinder" size="{p["wheel_radius"]} {WHEEL_HALF_WIDTH}" zaxis="0 1 0"
            contype="2" conaffinity="1" condim="3" friction="1 0.005 0.0001" density="0"/>
    </default>
    <default class="caster">
      <geom type="sphere" size="{CASTER_RADIUS}" contype="2" conaffinity="1" condim="1"
            priority="1" density="0"/>
    </default>
  </default>
  <worldbody>
    <geom name="ground" type="plane" size="0 0 1" contype="1" conaffinity="2"/>
{agents}
    <body name="payload" pos="{px} {py} {p["wheel_radius"] + ARM_HEIGHT}" euler="0 0 {psi}"
          gravcomp="1">
      <freejoint name="payload"/>
      <inertial pos="0 0 0" mass="{cfg["payload"]["mass"]}" diaginertia="{payload_inertia}"/>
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
    """``(model, data, q)``: the compiled ``n``-agent collective, its data reset to the initial
    state, and nhwmm's initial configuration ``q`` (n, 7) to pass to ``reset``."""
    xml, q = collective_mjcf(n)
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    reset(model, data, q)
    return model, data, q


def reset(model, data, q):
    """Reset ``data`` to the initial state (nhwmm's configuration ``q``, at rest), apply the
    constant controls and run ``mj_forward``. Bases and payload start at the poses compiled into
    the model; the arm angles come from ``q[:, 5:7]``."""
    mujoco.mj_resetData(model, data)
    for i, angles in enumerate(q[:, 5:7]):
        for joint, theta in zip((f"arm1_{i}", f"arm2_{i}"), angles, strict=True):
            data.qpos[model.joint(joint).qposadr[0]] = theta
    data.ctrl[:] = np.tile([WHEEL_TORQUE, WHEEL_TORQUE, 0.0, 0.0], len(q))
    mujoco.mj_forward(model, data)


def settled_state(model, data, q, steps):
    """The state after ``steps`` steps from the initial state (``reset``), simulated with the CG
    solver (the model's solver is left unchanged): the bases have settled on their contacts.
    ``data`` is left at that state."""
    solver = model.opt.solver
    model.opt.solver = SOLVERS["CG"]
    reset(model, data, q)
    mujoco.mj_step(model, data, nstep=steps)
    model.opt.solver = solver
    state = np.empty(mujoco.mj_stateSize(model, STATE))
    mujoco.mj_getState(model, data, state, STATE)
    return state


def restore(model, data, state):
    """Set ``data`` to a state returned by ``settled_state``."""
    mujoco.mj_setState(model, data, state, STATE)


def closure_gap(data, n):
    """Largest end-effector-to-grasp distance over the ``n`` agents, m."""
    return max(
        float(np.linalg.norm(data.site(f"ee_{i}").xpos - data.site(f"grasp_{i}").xpos))
        for i in range(n)
    )


def is_finite(data):
    """Whether position and velocity are finite."""
    return bool(np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel)))


def warning_count(data):
    """Total number of MuJoCo warnings raised so far (instabilities, bad contacts ...)."""
    return int(sum(w.number for w in data.warning))


def _base_tilt(data, n):
    """Largest base tilt (angle of the base z axis from the vertical) over the agents, rad."""
    return max(
        float(np.arccos(np.clip(data.body(f"base_{i}").xmat[8], -1.0, 1.0))) for i in range(n)
    )


def stability_report(n, seconds, solver):
    """Simulate ``seconds`` of the ``n``-agent collective with ``solver`` (a key of
    ``SOLVERS``) and return a dict of stability checks."""
    model, data, _ = build_collective(n)
    model.opt.solver = SOLVERS[solver]
    payload0 = data.body("payload").xpos.copy()
    base0 = data.body("base_0").xpos.copy()
    gap, tilt = closure_gap(data, n), 0.0
    for _ in range(round(seconds / model.opt.timestep / 100)):
        mujoco.mj_step(model, data, nstep=100)
        gap, tilt = max(gap, closure_gap(data, n)), max(tilt, _base_tilt(data, n))
    return {
        "nv": model.nv,
        "nefc": data.nefc,
        "seconds": data.time,
        "finite": is_finite(data),
        "warnings": warning_count(data),
        "max_gap_mm": 1e3 * gap,
        "max_tilt_deg": np.degrees(tilt),
        "payload_dz_mm": 1e3 * (data.body("payload").xpos[2] - payload0[2]),
        "payload_dx_m": data.body("payload").xpos[0] - payload0[0],
        "base0_dx_m": data.body("base_0").xpos[0] - base0[0],
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("agents", nargs="*", type=int, default=[2, 32], help="collective sizes")
    parser.add_argument("--seconds", type=float, default=3.0, help="simulated time per size")
    parser.add_argument("--solver", choices=sorted(SOLVERS), default="Newton")
    args = parser.parse_args()
    for n in args.agents:
        r = stability_report(n, args.seconds, args.solver)
        print(
            f"N={n} ({args.solver}, nv={r['nv']}, {r['nefc']} constraint rows): "
            f"{r['seconds']:.2f} s simulated, finite={r['finite']}, warnings={r['warnings']}, "
            f"max EE-grasp gap {r['max_gap_mm']:.3f} mm, "
            f"max base tilt {r['max_tilt_deg']:.3f} deg, "
            f"payload dz {r['payload_dz_mm']:+.3f} mm, payload dx {r['payload_dx_m']:+.3f} m, "
            f"base 0 dx {r['base0_dx_m']:+.3f} m"
        )


if __name__ == "__main__":
    main()
