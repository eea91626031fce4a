"""Wall-time benchmark of nhwmm from Python, with optional Pinocchio and MuJoCo comparisons.

Usage: ``python benches/bench.py [--quick] [--markdown]``. Plain aligned tables by default,
GitHub markdown with ``--markdown``. ``--quick`` uses fewer repetitions and shorter runs.

Every timing is a wall-clock ``time.perf_counter`` interval and each reported time is the median
over R repetitions (R = 5, ``--quick``: 2). Calls that are compared with each other (the two
case I variants, the four batch variants) alternate within each repetition so that background
load hits them alike; case I and the batch get one untimed warm-up call first. Nothing is
subtracted: each ``simulate`` call includes scenario resolution, setup, stepping and the
conversion of the recorded signals to numpy arrays. The real-time factor RTF is simulated time
divided by wall time (1 ms / wall time per step).

1. Case I end to end: ``simulate(preset("case1"))`` (2 agents, 20 s at dt = 1 ms, every step
   recorded), and the same with ``record_every = 100``, each on the scalar path
   (``kernel = "scalar"``) and on the SIMD lanes (``kernel = "auto"``), all four interleaved.
   Reported: the kernel that ran (``meta["kernel"]``), steps, recorded samples, median wall time,
   and the real-time factor RTF = simulated time / wall time.
2. Scaling in N: ``preset("formation", n_agents=N)`` for N in 2, 8, 32, 128, 256, 512, 1024, 4096,
   10000 (``--quick``: 2, 32, 256, 1024), with ``duration = max(0.2, 400 / N)`` s (``--quick``:
   ``max(0.05, 100 / N)``), i.e. a constant number of agent-steps per run, and
   ``record_every = 10**9`` (only the first and last samples), in three variants interleaved per
   N: the scalar path on one thread, the SIMD lanes on one thread, and the SIMD lanes with
   ``threads`` = the CPU count (agents split across threads within each step). Each variant is
   also run for one step, and that wall time (setup, the reach check along the reference, the
   conversion: 0.42 s at N = 10,000) is subtracted, so the columns are the stepping's cost.
   Reported per variant: us per agent-step ((wall - 1-step wall) / (steps - 1) / N) and RTF
   (dt / that per step), and the exponent k of the least-squares fit
   log(us per step) = a + k log N over N >= 256 (k = 1 is linear).
3. Batch: 16 copies of case I (5 s, ``record_every = 100``) through ``simulate_many`` with
   ``threads=1`` and with the default (all cores), each run alone on the scalar path
   (``kernel = "scalar"``, as every batch ran before batches in lanes) and with the default
   ``kernel = "auto"`` (the runs two by two side by side in the SIMD lanes). Reported: the
   median wall times, their ratio to the first, and whether every signal array of every run is
   bitwise equal (``np.array_equal``) between one thread and all cores.
4. Optional comparisons (columns of table 2; "not installed" when the import fails):
   * Pinocchio: what one agent of a decentralized collective would compute per RK4 step with
     Pinocchio, i.e. 4 x (``crba`` + ``nonLinearEffects`` + ``computeJointJacobians`` +
     ``getFrameJacobian`` of the "ee" frame), on the reference model of
     ``tests/reference_pinocchio.py``, called from Python under ``timeit`` (median over R
     repeats of an auto-ranged loop) at case I's initial configuration of agent 0. It includes
     the Python call overhead of 16 bound calls and covers model terms only (no constraint
     solve, no control), and it does not depend on N.
   * MuJoCo: the approximate collective of ``benches/mujoco_collective.py`` (contact wheels and
     casters, free-joint payload pinned to every end effector by connect constraints, RK4,
     1 ms, constant controls, no controller), timed as ``mj_step(model, data, nstep)``, each
     repetition starting from the same state (nhwmm's initial configuration after 0.1 s of
     untimed settling on the contacts), with the default Newton solver and with CG; the number
     of steps per repetition is sized from a short probe (0.3 s of wall time, ``--quick``
     0.15 s, within 20..3000 steps).
     ``--quick``: N = 2 and 32; otherwise the sizes of table 2 in order, a solver stopping after
     the first size that takes more than ``MUJOCO_STOP_US`` (10 ms) per step. The final state
     of each is checked: finite, MuJoCo warnings, largest end-effector-to-grasp gap.
5. Results at N = 256 (``--results-only`` runs just this section): ``formation(256)`` for 2 s,
   every step recorded; timed once per repetition (median of 2, ``--quick``: 1): the figures
   the CLI writes for it (``save_overview_figures`` + ``save_agent_figures``, dpi 120), the GIF
   (``animate``, 150 frames, dpi 72), ``save_npz`` (with its file size), ``to_pandas()`` of every
   agent signal, and ``nhwmm.view(result, save=...)`` (an ``.rrd``; "not installed" without
   rerun-sdk). The aim for figures + animation together: under 5 s (reported, not asserted).
6. A header (platform, CPU, CPU count, Python, numpy, nhwmm, pinocchio and mujoco versions,
   load average) and a closing summary of the targets: the range of us per agent-step at
   N >= 32 on one core (scalar and SIMD), the case I wall time on the lanes (record_every = 100,
   then every step, and the recording's extra cost), the real-time factor of the largest N on
   every core, the exponent k of the SIMD column and the batch speedup with the
   bitwise-equality verdict.
"""

import argparse
import os
import platform
import statistics
import sys
import textwrap
import time
import timeit
from pathlib import Path

import nhwmm._core as core
import numpy as np

REPO = Path(__file__).resolve().parents[1]
AGENTS = (2, 8, 32, 128, 256, 512, 1024, 4096, 10000)
QUICK_AGENTS = (2, 32, 256, 1024)
FIT_FROM = 256
"""The fitted exponent of table 2 is taken from N = FIT_FROM on (the issue's range 256..10,000)."""
KERNELS = ("scalar", "auto")
"""Table rows compare the scalar reference path with the SIMD lanes (``kernel = "auto"``)."""
BATCH_RUNS = 16
MUJOCO_STOP_US = 10_000.0
"""A MuJoCo solver is not tried on larger N once a size takes more than this per step, us."""
MUJOCO_SETTLE_STEPS = 100
"""Untimed MuJoCo steps (0.1 s, CG solver) letting the bases settle on their contacts; every
timed repetition starts from the state reached."""
MUJOCO_PROBE_STEPS = 5
"""Untimed MuJoCo steps estimating the cost of a step, to size the timed repetitions."""
MUJOCO_STEP_RANGE = (20, 3000)
"""Bounds of the number of MuJoCo steps per timed repetition (3000 = 3 s simulated)."""

try:
    import pinocchio as pin

    sys.path.insert(0, str(REPO / "tests"))
    import reference_pinocchio as pin_ref
except ImportError:
    pin = None

try:
    import mujoco

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import mujoco_collective
except ImportError:
    mujoco = None


def median_walls(fns, reps):
    """Median wall times of ``fns`` over ``reps`` rounds, each round calling every function once
    in turn (so that background load affects them alike), and each one's last return value."""
    walls = [[] for _ in fns]
    results = [None] * len(fns)
    for _ in range(reps):
        for i, fn in enumerate(fns):
            start = time.perf_counter()
            results[i] = fn()
            walls[i].append(time.perf_counter() - start)
    return [statistics.median(w) for w in walls], results


def bench_case1(reps):
    """Rows of table 1: case I recording every step, and recording every 100 steps, on the
    scalar path and on the SIMD lanes."""
    configs = {}
    for kernel in KERNELS:
        for every in (1, 100):
            cfg = core.preset("case1")
            cfg["record_every"] = every
            cfg["kernel"] = kernel
            label = "every step" if every == 1 else "record_every = 100"
            configs[f"{label}, kernel = {kernel}"] = cfg
    for cfg in configs.values():
        core.simulate(cfg)
    calls = [lambda cfg=cfg: core.simulate(cfg) for cfg in configs.values()]
    walls, runs = median_walls(calls, reps)
    return [
        {
            "label": label,
            "steps": run["meta"]["steps"],
            "samples": len(run["signals"]["t"]),
            "wall": wall,
            "rtf": cfg["duration"] / wall,
            "kernel": run["meta"]["kernel"],
        }
        for (label, cfg), wall, run in zip(configs.items(), walls, runs, strict=True)
    ]


RAPIER_AGENTS = (2, 8)
"""Sizes at which the rapier plant is timed (column [c] of table 2)."""


def bench_rapier(reps, quick):
    """us per agent-step of the rapier plant (default settings: 4 substeps, 20 iterations) on
    formation(N) for N in RAPIER_AGENTS, same loop and controllers as the analytic rows."""
    out = {}
    for n in RAPIER_AGENTS:
        cfg = core.preset("formation", n_agents=n)
        cfg["plant"] = "rapier"
        cfg["duration"] = 0.1 if quick else 0.3
        cfg["record_every"] = 10**9
        (wall,), (run,) = median_walls([lambda cfg=cfg: core.simulate(cfg)], reps)
        out[n] = 1e6 * wall / run["meta"]["steps"] / n
    return out


SCALING_VARIANTS = (
    ("scalar", 1),
    ("auto", 1),
    ("auto", os.cpu_count() or 1),
)
"""Table 2's nhwmm columns: (kernel, threads within a step)."""


def bench_scaling(reps, quick):
    """Per-N results of table 2 (nhwmm columns: scalar, SIMD on one core, SIMD on every core
    within each step), interleaved per N, and the fitted exponents k of the one-core columns."""
    results = []
    agents = QUICK_AGENTS if quick else AGENTS
    for n in agents:
        cfgs, setups = [], []
        for kernel, threads in SCALING_VARIANTS:
            cfg = core.preset("formation", n_agents=n)
            cfg["duration"] = max(0.05, 100.0 / n) if quick else max(0.2, 400.0 / n)
            cfg["record_every"] = 10**9
            cfg["kernel"] = kernel
            cfg["threads"] = threads
            cfgs.append(cfg)
            one = dict(cfg)
            one["duration"] = cfg["dt"]
            setups.append(one)
        calls = [lambda cfg=cfg: core.simulate(cfg) for cfg in cfgs + setups]
        walls, runs = median_walls(calls, reps)
        row = {"n": n, "steps": runs[0]["meta"]["steps"], "variants": []}
        k = len(cfgs)
        for cfg, wall, one_wall, run in zip(cfgs, walls[:k], walls[k:], runs[:k], strict=True):
            # the stepping alone: a 1-step run's wall (setup, reach check, conversion) subtracted
            us_step = 1e6 * (wall - one_wall) / (run["meta"]["steps"] - 1)
            row["variants"].append(
                {
                    "kernel": run["meta"]["kernel"],
                    "threads": cfg["threads"],
                    "wall": wall,
                    "us_step": us_step,
                    "us_agent_step": us_step / n,
                    "rtf": cfg["dt"] * 1e6 / us_step,
                }
            )
        results.append(row)
    fits = []
    for v in range(len(SCALING_VARIANTS)):
        rows = [r for r in results if r["n"] >= FIT_FROM]
        if len(rows) >= 2:
            k, _ = np.polyfit(
                np.log([r["n"] for r in rows]),
                np.log([r["variants"][v]["us_step"] for r in rows]),
                1,
            )
            fits.append(float(k))
        else:
            fits.append(float("nan"))
    return results, fits


def _same_signals(a, b):
    """Whether two lists of run outputs have bitwise equal signal arrays."""
    return all(
        x.keys() == y.keys()
        and "error" not in x
        and "error" not in y
        and x["signals"].keys() == y["signals"].keys()
        and all(np.array_equal(x["signals"][k], y["signals"][k]) for k in x["signals"])
        for x, y in zip(a, b, strict=True)
    )


def bench_batch(reps):
    """Table 3: ``simulate_many`` on one thread vs all cores, each run alone on the scalar path
    (``kernel = "scalar"``, how every batch ran before batches in lanes) and the default
    (``auto``: case I's runs two by two side by side in the SIMD lanes), and result equality."""

    def configs(kernel):
        out = []
        for _ in range(BATCH_RUNS):
            cfg = core.preset("case1")
            cfg["duration"] = 5.0
            cfg["record_every"] = 100
            cfg["kernel"] = kernel
            out.append(cfg)
        return out

    alone, lanes = configs("scalar"), configs("auto")
    core.simulate_many(lanes)
    walls, runs = median_walls(
        [
            lambda: core.simulate_many(alone, threads=1),
            lambda: core.simulate_many(alone),
            lambda: core.simulate_many(lanes, threads=1),
            lambda: core.simulate_many(lanes),
        ],
        reps,
    )
    return {
        "walls": walls,
        "identical": _same_signals(runs[0], runs[1]) and _same_signals(runs[2], runs[3]),
        "kernel": runs[3][0]["meta"]["kernel"],
        "signals": len(runs[0][0]["signals"]),
    }


def bench_pinocchio(reps):
    """Pinocchio model terms of one agent per RK4 step (4 stages), us, or None."""
    if pin is None:
        return None
    model, data = pin_ref.build_model()
    frame = model.getFrameId(pin_ref.EE_FRAME)
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    q = core.simulate(dict(core.preset("case1"), duration=0.001))["signals"]["q"][0, 0]
    qdot = np.array([0.1, 0.02, 0.05, 2.0, 1.9, 0.3, -0.2])
    crba, nle = pin.crba, pin.nonLinearEffects
    jacobians, frame_jacobian = pin.computeJointJacobians, pin.getFrameJacobian

    def agent_step():
        for _ in range(4):
            crba(model, data, q)
            nle(model, data, q, qdot)
            jacobians(model, data, q)
            frame_jacobian(model, data, frame, world)

    timer = timeit.Timer(agent_step)
    number, _ = timer.autorange()
    return 1e6 * statistics.median(timer.repeat(reps, number)) / number


def _time_mujoco(model, data, state, n, reps, target_seconds):
    """Median us per ``mj_step`` of the ``n``-agent collective over ``reps`` repetitions, each
    starting from ``state``, the steps per repetition, and the checks of the final state."""
    mujoco_collective.restore(model, data, state)
    start = time.perf_counter()
    mujoco.mj_step(model, data, nstep=MUJOCO_PROBE_STEPS)
    estimate = (time.perf_counter() - start) / MUJOCO_PROBE_STEPS
    low, high = MUJOCO_STEP_RANGE
    steps = int(np.clip(round(target_seconds / estimate), low, high))

    def run():
        mujoco_collective.restore(model, data, state)
        start = time.perf_counter()
        mujoco.mj_step(model, data, nstep=steps)
        return time.perf_counter() - start

    us_step = 1e6 * statistics.median(run() for _ in range(reps)) / steps
    return {
        "us_step": us_step,
        "rtf": model.opt.timestep * 1e6 / us_step,
        "steps": steps,
        "finite": mujoco_collective.is_finite(data),
        "warnings": mujoco_collective.warning_count(data),
        "gap_mm": 1e3 * mujoco_collective.closure_gap(data, n),
    }


def bench_mujoco(reps, quick):
    """``{(N, solver): result}`` of the MuJoCo collective, or None when MuJoCo is missing."""
    if mujoco is None:
        return None
    sizes = (2, 32) if quick else AGENTS
    target_seconds = 0.15 if quick else 0.3
    active = list(mujoco_collective.SOLVERS)
    results = {}
    for n in sizes:
        if not active:
            break
        model, data, q = mujoco_collective.build_collective(n)
        state = mujoco_collective.settled_state(model, data, q, MUJOCO_SETTLE_STEPS)
        for solver in list(active):
            model.opt.solver = mujoco_collective.SOLVERS[solver]
            result = _time_mujoco(model, data, state, n, reps, target_seconds)
            results[n, solver] = result
            if not quick and result["us_step"] > MUJOCO_STOP_US:
                active.remove(solver)
    return results


def render(headers, rows, markdown):
    """Lines of a table: GitHub markdown, or plain text with aligned columns."""
    cells = [[str(c) for c in row] for row in rows]
    if markdown:
        lines = ["| " + " | ".join(headers) + " |"]
        aligns = [":---"] + ["---:"] * (len(headers) - 1)
        lines.append("|" + "|".join(aligns) + "|")
        lines += ["| " + " | ".join(row) + " |" for row in cells]
        return lines
    widths = [max(len(h), *(len(row[i]) for row in cells)) for i, h in enumerate(headers)]

    def line(row):
        return "  ".join(
            c.ljust(w) if i == 0 else c.rjust(w)
            for i, (c, w) in enumerate(zip(row, widths, strict=True))
        ).rstrip()

    return [line(headers), "  ".join("-" * w for w in widths)] + [line(row) for row in cells]


def _cpu_name():
    """The CPU model name from /proc/cpuinfo, else ``platform.processor()``."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for entry in f:
                if entry.startswith("model name"):
                    return entry.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def _load():
    """The 1-minute load average as text, or "n/a"."""
    try:
        return f"{os.getloadavg()[0]:.2f}"
    except OSError:
        return "n/a"


def _fmt(value, digits=1):
    """A number with ``digits`` decimals, thousands separated."""
    return f"{value:,.{digits}f}"


def _optional_version(module):
    return module.__version__ if module is not None else "not installed"


def notes(texts, markdown, nested=False):
    """Lines of free-text notes: markdown bullets, or plain paragraphs wrapped at 100 columns
    (``nested``: one level deeper)."""
    if markdown:
        return [("  - " if nested else "- ") + text for text in texts]
    first, rest = ("  ", "      ") if nested else ("", "    ")
    return [
        line
        for text in texts
        for line in textwrap.wrap(text, 100, initial_indent=first, subsequent_indent=rest)
    ]


def header_lines(quick, reps, markdown):
    """The title and the machine and version description printed before the tables."""
    title = (
        f"nhwmm {core.__version__} benchmark ({'quick' if quick else 'full'} run, "
        f"medians over R = {reps} repetitions)"
    )
    machine = [
        f"machine: {platform.platform()}, {_cpu_name()}, {os.cpu_count()} CPUs",
        f"python {platform.python_version()}, numpy {np.__version__}, "
        f"pinocchio {_optional_version(pin)}, mujoco {_optional_version(mujoco)}",
        f"load average at start: {_load()}",
    ]
    return [f"## {title}" if markdown else title, *notes(machine, markdown)]


def _title(text, markdown):
    return ["", f"### {text}" if markdown else text, ""]


def case1_lines(rows, markdown):
    headers = ["case I (2 agents, 20 s, dt = 1 ms)", "kernel ran", "steps", "samples",
               "wall [ms]", "RTF"]
    table = [
        [r["label"], r["kernel"], r["steps"], r["samples"], _fmt(1e3 * r["wall"]),
         f"{r['rtf']:,.0f}x"]
        for r in rows
    ]
    return _title("1. Case I end to end", markdown) + render(headers, table, markdown)


def _mujoco_cells(mujoco_results, n, solver):
    if mujoco_results is None:
        return ["not installed", "not installed"]
    result = mujoco_results.get((n, solver))
    if result is None:
        return ["-", "-"]
    return [_fmt(result["us_step"]), f"{result['rtf']:,.2f}x"]


def scaling_lines(results, fits, pin_us, mujoco_results, markdown, rapier=None):
    rapier = rapier or {}
    variant_headers = []
    for kernel, threads in SCALING_VARIANTS:
        name = f"{'scalar' if kernel == 'scalar' else 'SIMD'}, {threads} thread" + (
            "s" if threads > 1 else ""
        )
        variant_headers += [f"{name}: us/agent-step", f"{name}: RTF"]
    headers = [
        "N",
        "steps",
        *variant_headers,
        "rapier plant us/agent-step [c]",
        "Pinocchio us/agent-step [a]",
        "MuJoCo Newton us/step [b]",
        "MuJoCo Newton RTF",
        "MuJoCo CG us/step [b]",
        "MuJoCo CG RTF",
    ]
    pin_cell = "not installed" if pin_us is None else _fmt(pin_us, 2)
    table = [
        [
            r["n"],
            r["steps"],
            *[
                cell
                for v in r["variants"]
                for cell in (_fmt(v["us_agent_step"], 3), f"{v['rtf']:,.1f}x")
            ],
            _fmt(rapier[r["n"]], 1) if r["n"] in rapier else "-",
            pin_cell,
            *_mujoco_cells(mujoco_results, r["n"], "Newton"),
            *_mujoco_cells(mujoco_results, r["n"], "CG"),
        ]
        for r in results
    ]
    lines = _title("2. Cost per RK4 step, formation of N agents", markdown)
    lines += render(headers, table, markdown)
    kernels = sorted({v["kernel"] for r in results for v in r["variants"]})
    lines += [
        "",
        f"fitted exponent of us/step ~ N^k for N >= {FIT_FROM}: "
        + ", ".join(
            f"{kernel} with {threads} thread{'s' if threads > 1 else ''}: k = {k:.3f}"
            for (kernel, threads), k in zip(SCALING_VARIANTS, fits, strict=True)
        ),
        "",
    ]
    lines += notes(
        [
            "nhwmm: the whole closed-loop simulation (dynamics of the closed chain, closure "
            "stabilization, decentralized control of every agent), Python call included. "
            "Columns: kernel = \"scalar\" (the reference path) and kernel = \"auto\" (SIMD "
            f"lanes; ran: {', '.join(kernels)}), with threads = 1 and threads = CPU count "
            "(agents split across threads within each step).",
            "[a] Pinocchio: model terms of one agent only, 4 x (crba + nonLinearEffects + "
            "computeJointJacobians + getFrameJacobian) per RK4 step, called in a Python loop "
            "under timeit: includes the Python/binding overhead of 16 calls, no constraint "
            "solve, no control; measured once, independent of N.",
            "[b] MuJoCo: an approximation built by benches/mujoco_collective.py, not the nhwmm "
            "model: contact wheels with friction (vs nhwmm's exact nonholonomic constraints), "
            "casters, gravity, free-joint payload pinned to every end effector by connect "
            "constraints (one island); RK4, 1 ms; constant wheel torques and no controller "
            "(simulation cost only). Its N = 2 is the case I bar payload, nhwmm's N = 2 row "
            f"the formation disc. '-': not run (--quick, or the solver exceeded "
            f"{MUJOCO_STOP_US / 1e3:.0f} ms per step at a smaller N).",
            "[c] the same formation, loop and controllers on the rapier plant (plant = "
            "\"rapier\", docs/rapier.md: 3D contact physics, 4 rapier steps of 20 solver "
            f"iterations per 1 ms), N in {RAPIER_AGENTS}, 0.3 s (--quick 0.1 s) per run.",
        ],
        markdown,
    )
    if mujoco_results:
        lines += notes(
            [
                f"MuJoCo runs, each from the state reached after {MUJOCO_SETTLE_STEPS} untimed "
                "settling steps, and the state after the last one:"
            ],
            markdown,
        )
        lines += notes(
            [
                f"N={n} {solver}: {r['steps']} steps ({r['steps'] / 1e3:.3f} s simulated), "
                f"{'finite' if r['finite'] else 'NOT FINITE'}, {r['warnings']} warnings, "
                f"EE-grasp gap {r['gap_mm']:.3f} mm"
                for (n, solver), r in mujoco_results.items()
            ],
            markdown,
            nested=True,
        )
    return lines


def batch_lines(batch, markdown):
    headers = [
        f"{BATCH_RUNS} x case I (5 s, record_every = 100)",
        "wall [ms]",
        "speedup",
        "bitwise identical",
    ]
    identical = "yes" if batch["identical"] else "NO"
    ref = batch["walls"][0]
    names = [
        "each alone, scalar, threads=1",
        f"each alone, scalar ({os.cpu_count()} CPUs)",
        f"two by two in the lanes ({batch['kernel']}), threads=1",
        f"two by two in the lanes ({batch['kernel']}, {os.cpu_count()} CPUs)",
    ]
    table = [
        [name, _fmt(1e3 * w), f"{ref / w:.2f}x", "reference" if k == 0 else ""]
        for k, (name, w) in enumerate(zip(names, batch["walls"], strict=True))
    ]
    table[-1][-1] = f"{identical} (1 vs all CPUs, {BATCH_RUNS} runs x {batch['signals']} signals)"
    return _title("3. Batch of independent runs", markdown) + render(headers, table, markdown)


RESULTS_AGENTS = 256


def bench_results(reps):
    """Wall times of the result tools on a 2 s run of 256 agents (see the module doc, 5.)."""
    import tempfile

    import matplotlib

    matplotlib.use("Agg")
    import nhwmm
    from nhwmm import animation, plotting

    result = nhwmm.simulate(nhwmm.formation(RESULTS_AGENTS).replace(duration=2.0, record_every=1),
                            progress=False)
    times = {"figures": [], "animation": [], "npz": [], "pandas": [], "rrd": []}
    npz_bytes = 0
    try:
        import rerun  # noqa: F401

        have_rerun = True
    except ImportError:
        have_rerun = False
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for _ in range(reps):
            t0 = time.perf_counter()
            plotting.save_overview_figures(result, out)
            plotting.save_agent_figures(result, out)
            t1 = time.perf_counter()
            animation.animate(result, out / "animation.gif")
            t2 = time.perf_counter()
            path = result.save_npz(out / "result.npz")
            t3 = time.perf_counter()
            result.to_pandas()
            t4 = time.perf_counter()
            if have_rerun:
                nhwmm.view(result, save=out / "run.rrd")
            t5 = time.perf_counter()
            npz_bytes = path.stat().st_size
            for key, dt in zip(times, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4)):
                times[key].append(dt)
    med = {k: statistics.median(v) for k, v in times.items()}
    if not have_rerun:
        med["rrd"] = None
    return {"samples": result.n_samples, "npz_mb": npz_bytes / 1e6, **med}


def results_lines(res, markdown):
    headers = [f"{RESULTS_AGENTS} agents, 2 s, {res['samples']} samples", "wall [s]"]
    rows = [
        ["figures (overview + agents.png)", f"{res['figures']:.2f}"],
        ["animation.gif (150 frames)", f"{res['animation']:.2f}"],
        ["figures + animation (aim < 5 s)", f"{res['figures'] + res['animation']:.2f}"],
        [f"save_npz ({res['npz_mb']:.0f} MB)", f"{res['npz']:.2f}"],
        ["to_pandas() (every agent signal)", f"{res['pandas']:.2f}"],
        ["view(save=.rrd)", "not installed" if res["rrd"] is None else f"{res['rrd']:.2f}"],
    ]
    return _title("4. Result tools at N = 256", markdown) + render(headers, rows, markdown)


def summary_line(case1, results, fits, batch):
    def per_agent(v):
        return [r["variants"][v]["us_agent_step"] for r in results if r["n"] >= 32]

    scalar, simd = per_agent(0), per_agent(1)
    by_label = {r["label"]: r for r in case1}
    simd1 = by_label["every step, kernel = auto"]
    simd100 = by_label["record_every = 100, kernel = auto"]
    largest = results[-1]
    return (
        f"summary: us per agent-step at N >= 32, one core: scalar {min(scalar):.3f}.."
        f"{max(scalar):.3f}, SIMD {min(simd):.3f}..{max(simd):.3f} | case I wall (SIMD): "
        f"{1e3 * simd100['wall']:.1f} ms with record_every = 100, "
        f"{1e3 * simd1['wall']:.1f} ms every step (+"
        f"{100 * (simd1['wall'] / simd100['wall'] - 1):.0f} %) | N = {largest['n']}: "
        f"{largest['variants'][2]['rtf']:.2f}x real time on {largest['variants'][2]['threads']} "
        f"threads | exponent (SIMD, one core, N >= {FIT_FROM}): k = {fits[1]:.3f} | "
        f"batch: lanes {batch['walls'][1] / batch['walls'][3]:.2f}x the scalar runs alone on "
        f"{os.cpu_count()} CPUs, {batch['walls'][2] / batch['walls'][3]:.2f}x 1 vs all CPUs "
        f"({'bitwise identical' if batch['identical'] else 'RESULTS DIFFER'})"
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions, shorter runs")
    parser.add_argument("--markdown", action="store_true", help="print GitHub markdown tables")
    parser.add_argument("--results-only", action="store_true",
                        help="only the result tools at N = 256 (figures, animation, npz, ...)")
    args = parser.parse_args()
    reps = 2 if args.quick else 5
    if args.results_only:
        reps = 1 if args.quick else 2
        res = bench_results(reps)
        print("\n".join(header_lines(args.quick, reps, args.markdown)
                        + results_lines(res, args.markdown)))
        return

    start = time.perf_counter()
    case1 = bench_case1(reps)
    results, fits = bench_scaling(reps, args.quick)
    rapier = bench_rapier(reps, args.quick)
    batch = bench_batch(reps)
    pin_us = bench_pinocchio(reps)
    mujoco_results = bench_mujoco(reps, args.quick)
    res = bench_results(1 if args.quick else 2)
    elapsed = time.perf_counter() - start

    lines = header_lines(args.quick, reps, args.markdown)
    lines += case1_lines(case1, args.markdown)
    lines += scaling_lines(results, fits, pin_us, mujoco_results, args.markdown, rapier)
    lines += batch_lines(batch, args.markdown)
    lines += results_lines(res, args.markdown)
    lines += [""]
    lines += notes(
        [f"load average at end: {_load()}; benchmark took {elapsed:.0f} s"], args.markdown
    )
    lines += ["", summary_line(case1, results, fits, batch)]
    print("\n".join(lines))


if __name__ == "__main__":
    main()
