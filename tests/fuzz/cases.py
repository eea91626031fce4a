"""Generated hostile inputs: case ``(seed, index)`` -> a :class:`Case` to run.

Every case is rebuilt from ``random.Random(f"{seed}:{index}")`` alone, so a case found failing
is reproduced with ``python tests/fuzz/worker.py --seed SEED --case INDEX``.

The keys fuzzed come from the resolved presets (``_core.preset``: every leaf of case1, case2 and
a 3-agent formation), the fields of ``WmmParams`` (``WmmParams.field_names()``, set in the agents'
``params`` / ``model`` tables and in ``simulate_single``), the Wmm methods (their Python
signatures) and the ``control`` keys; a key added to any of them is fuzzed without changing this
file. Runs are kept short (``duration`` 0.003-0.03 s) unless the case is about the run length.
"""

from __future__ import annotations

import copy
import inspect
import math
import os
import random
import reprlib
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

import nhwmm
from nhwmm import _core

# ---- what a case is --------------------------------------------------------------------------


@dataclass
class Case:
    """One generated input: ``run()`` performs it and returns what the API returned.

    ``allow`` lists exception classes accepted besides the project's errors, MemoryError and
    KeyboardInterrupt: only where a value goes to a float parameter of a function signature
    (``psi``, ``dt``, ``elbow``), TypeError for no real number and OverflowError for an integer
    beyond the float range, as for any Python function (see :func:`_scalar_allow`).
    ``cli`` marks command-line cases: ``run()`` returns the exit code.
    """

    category: str
    target: str
    detail: str
    run: Callable[[], Any]
    allow: tuple[type[BaseException], ...] = ()
    cli: bool = False
    cleanup: list[Callable[[], None]] = field(default_factory=list)


_REPR = reprlib.Repr()
_REPR.maxlevel = 4
_REPR.maxstring = 60
_REPR.maxother = 80
_REPR.maxlist = 6
_REPR.maxtuple = 6
_REPR.maxdict = 6
_REPR.maxlong = 60


def show(value: Any, width: int = 240) -> str:
    """A short, safe repr (deep nesting and 400-digit integers included)."""
    try:
        text = _REPR.repr(value)
    except Exception as e:  # noqa: BLE001 -- a repr that fails is still to be shown
        text = f"<unrepresentable {type(value).__name__}: {type(e).__name__}>"
    return text if len(text) <= width else text[: width - 3] + "..."


# ---- the schema, introspected ---------------------------------------------------------------

RUN_LENGTH_KEYS = ("duration", "dt", "record_every")
"""Keys that set how long a run is: only these keep a hostile value that could lengthen it."""

GAIN_KEYS_SINGLE = ("ee_kp", "ee_kv", "ee_kf", "base_kp", "base_kv", "null_space",
                    "force_filter_time", "singularity_threshold")
"""The ``control`` keys of one agent (AgentController, simulate_single); the collective's
``control`` table is walked from the presets."""


RUN_SETTINGS = {"record_limit": 1e9, "closure_limit": 1e-3, "divergence_limit": 1e6}
"""The run settings, with the values the fuzzed presets start from (``record_limit``, automatic
by default, is absent from a resolved preset; 1e9 bytes fits the workers' 3 GB limit)."""


@cache
def presets() -> dict[str, dict[str, Any]]:
    """The resolved presets, each with every WmmParams field spelled out in agent 0's ``params``
    and agent 1's ``model`` (the resolved tables list only differences), and every run setting
    of :data:`RUN_SETTINGS` given explicitly."""
    out = {"case1": _core.preset("case1"), "case2": _core.preset("case2"),
           "formation": _core.preset("formation", 3)}
    defaults = nhwmm.WmmParams().to_dict()
    for config in out.values():
        for key, value in RUN_SETTINGS.items():
            config.setdefault(key, value)
        config["agents"][0]["params"] = dict(defaults)
        config["agents"][1]["model"] = dict(defaults)
    return out


def leaves(node: Any, path: tuple = ()) -> list[tuple]:
    """Paths (tuples of keys and list indices) to every leaf and every table of ``node``."""
    out = [path] if path else []
    if isinstance(node, dict):
        for k, v in node.items():
            out += leaves(v, (*path, k))
    elif isinstance(node, list) and node and isinstance(node[0], (dict, list)):
        for i, v in enumerate(node):
            out += leaves(v, (*path, i))
    return out


@cache
def preset_paths() -> dict[str, list[tuple]]:
    return {name: leaves(config) for name, config in presets().items()}


@cache
def single_template() -> dict[str, Any]:
    """A complete ``simulate_single`` config: WmmParams fields introspected, references taken
    from the case1 preset's reference keys that a single run reads."""
    ref = presets()["case1"]["reference"]
    line = {k: copy.deepcopy(ref[k]) for k in ("origin", "velocity", "amplitude", "omega", "phase")}
    control = {k: v for k, v in presets()["case1"]["control"].items() if k in GAIN_KEYS_SINGLE}
    return {
        "params": nhwmm.WmmParams().to_dict(),
        "model": nhwmm.WmmParams().to_dict(),
        "control": control,
        "ee_reference": line,
        "base_reference": copy.deepcopy(line),
        "initial_ee_offset": [-0.05, 0.05],
        "initial_base_offset": [-0.05, 0.02],
        "initial_heading": 0.0,
        "elbow": -1.0,
        "dt": 1e-3,
        "duration": 0.02,
        "record_every": 1,
    }


def wmm_methods() -> dict[str, list[str]]:
    """Every public method of Wmm and its parameter names (from the Python signature)."""
    w = nhwmm.Wmm()
    out = {}
    for name in dir(w):
        attr = getattr(w, name)
        if name.startswith("_") or not callable(attr):
            continue
        out[name] = list(inspect.signature(attr).parameters)
    return out


ARG_SIZES = {"q": 7, "qdot": 7, "nu": 4, "tau": 4, "f_ee": 2, "base": 3, "target": 2,
             "ee_force": 2, "wrist_force": 2}
SCALAR_ARGS = {"elbow": 1.0, "psi": 0.3, "dt": 1e-3}


def valid_arg(name: str, rng: random.Random) -> Any:
    if name in SCALAR_ARGS:
        return SCALAR_ARGS[name]
    n = ARG_SIZES.get(name, 2)
    return np.array([rng.uniform(-1, 1) for _ in range(n)])


# ---- hostile values ---------------------------------------------------------------------------


def deep(rng: random.Random, leaf: Any = 1.0) -> Any:
    """A value nested 2 to 20,000 levels deep in dicts or lists."""
    depth = rng.choice([2, 5, 65, 70, 700, 5000, 20000])
    v = leaf
    as_dict = rng.random() < 0.5
    for _ in range(depth):
        v = {"a": v} if as_dict else [v]
    return v


def hostile_array(rng: random.Random, like: Any) -> Any:
    """An array-like that is wrong in shape, dtype or content."""
    base = np.asarray(like, dtype=float) if _is_numeric_array(like) else np.zeros(2)
    n = base.size or 2
    kind = rng.choice(["nan", "inf", "huge", "complex", "int", "object", "bool", "str", "float32",
                       "shape+", "shape-", "2d", "row", "0d", "empty", "list", "fortran",
                       "strided", "big_elems", "none"])
    if kind == "nan":
        a = base.copy().ravel()
        a[rng.randrange(n) if a.size else 0:][:1] = np.nan
        return a.reshape(base.shape)
    if kind == "inf":
        a = base.copy().ravel()
        if a.size:
            a[rng.randrange(a.size)] = rng.choice([np.inf, -np.inf])
        return a.reshape(base.shape)
    if kind == "huge":
        return base * 0 + rng.choice([1e154, 1e200, 1e300, -1e308, 5e-324])
    if kind == "complex":
        return base.astype(complex) + 1j
    if kind == "int":
        return base.astype(np.int64)
    if kind == "object":
        return np.array(list(base.ravel()) if base.size else [None], dtype=object)
    if kind == "bool":
        return base.astype(bool)
    if kind == "str":
        return np.array(["1.0"] * n)
    if kind == "float32":
        return base.astype(np.float32)
    if kind == "shape+":
        return np.append(base.ravel(), 0.0)
    if kind == "shape-":
        return base.ravel()[:-1]
    if kind == "2d":
        return np.ones((n, 2))
    if kind == "row":
        return base.reshape(1, -1)
    if kind == "0d":
        return np.array(1.0)
    if kind == "empty":
        return np.zeros((0,))
    if kind == "list":
        return [float(x) for x in base.ravel()] + rng.choice([[], [float("nan")], ["x"]])
    if kind == "fortran":
        return np.asfortranarray(np.ones((n, 3)))
    if kind == "strided":
        return np.arange(2 * n, dtype=float)[::2] * 0.1
    if kind == "big_elems":
        return [10**400] * n
    return None


def _is_numeric_array(x: Any) -> bool:
    try:
        a = np.asarray(x)
    except Exception:  # noqa: BLE001
        return False
    return a.dtype.kind in "fiu" and a.size < 10_000


def hostile(rng: random.Random, original: Any, run_length: bool = False) -> Any:
    """A value to put where ``original`` was: NaN, Inf, huge, negative, zero, wrong types,
    shapes and dtypes, deep nesting, or a plausible but scaled value."""
    kind = rng.choice(["nan", "inf", "huge", "tiny", "negative", "zero", "bigint", "bool", "none",
                       "string", "complex", "npscalar", "array", "array", "deep", "dict",
                       "list", "scaled", "scaled", "bytes", "set", "object", "int64max"])
    if kind == "nan":
        return rng.choice([math.nan, -math.nan, np.float64("nan"), [math.nan, 0.0]])
    if kind == "inf":
        return rng.choice([math.inf, -math.inf, np.float32("inf")])
    if kind == "huge":
        return rng.choice([1e308, -1e308, 1.7976931348623157e308, 1e200, 1e154, 1e20])
    if kind == "tiny":
        return rng.choice([5e-324, 1e-300, -1e-300, 2.2e-308])
    if kind == "negative":
        if isinstance(original, (int, float)) and not isinstance(original, bool):
            return -abs(original) - rng.choice([0, 1, 1e-9])
        if isinstance(original, list):
            return [-abs(x) if isinstance(x, (int, float)) else x for x in original]
        return -1
    if kind == "zero":
        return rng.choice([0, 0.0, -0.0, [0.0, 0.0], np.float64(0)])
    if kind == "bigint":
        return rng.choice([10**400, -(10**400), 2**64, -(2**63) - 1, 2**1024])
    if kind == "int64max":
        return rng.choice([2**63 - 1, 2**53 + 1, 2**32, -(2**31)])
    if kind == "bool":
        return rng.choice([True, False, np.bool_(True)])
    if kind == "none":
        return None
    if kind == "string":
        return rng.choice(["", "abc", "1.0", "nan", "inf", "paper", "prioritized", "\x00",
                           "é" * 10, "x" * 100_000])
    if kind == "complex":
        return rng.choice([3 + 4j, np.complex128(3 + 4j), complex(math.nan, 0)])
    if kind == "npscalar":
        return rng.choice([np.float32(math.nan), np.int64(-1), np.float16(65504),
                           np.uint8(255), np.longdouble(1e308) * 10, np.int8(-128),
                           np.clongdouble(1 + 2j), np.datetime64("2020-01-01"), np.str_("1")])
    if kind == "array":
        return hostile_array(rng, original)
    if kind == "deep":
        return deep(rng, rng.choice([1.0, math.nan, "x"]))
    if kind == "dict":
        return rng.choice([{}, {"a": 1}, {"mass": 1.0}, {1: 2}])
    if kind == "list":
        if isinstance(original, list):
            return rng.choice([original + original[:1], original[:-1], [], [original],
                               original * 50])
        return rng.choice([[original], [], [1.0, 2.0, 3.0]])
    if kind == "scaled":
        return scaled(rng, original, run_length)
    if kind == "bytes":
        return rng.choice([b"1.0", bytearray(b"\xff"), memoryview(b"ab")])
    if kind == "set":
        return {1.0, 2.0}
    return object()


def scaled(rng: random.Random, original: Any, run_length: bool) -> Any:
    """``original`` times a power of ten (negated at times); the type is kept. For run-length
    keys only factors that shorten the run or that must be refused (memory) are drawn."""
    if run_length:
        powers = [-9, -6, -3, -1, 0, 8, 12, 300]
    else:
        powers = [-300, -12, -6, -2, -1, 1, 2, 6, 12, 100, 300]
    f = 10.0 ** rng.choice(powers) * rng.choice([1, 1, -1])
    if isinstance(original, bool) or original is None:
        return original
    if isinstance(original, int):
        if abs(original) > 2**60 or abs(f) >= 1e18:
            return original * 10**18
        return int(original * f)
    if isinstance(original, float):
        return original * f
    if isinstance(original, list):
        return [scaled(rng, x, run_length) for x in original]
    return original


# ---- helpers to set values at a path ----------------------------------------------------------


def set_at(config: Any, path: tuple, value: Any) -> None:
    node = config
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value


def get_at(config: Any, path: tuple) -> Any:
    node = config
    for p in path:
        node = node[p]
    return node


def dotted(path: tuple) -> str:
    return ".".join(str(p) for p in path)


def short_run(rng: random.Random, config: dict[str, Any]) -> dict[str, Any]:
    config["duration"] = rng.choice([0.003, 0.01, 0.02, 0.03])
    config["record_every"] = rng.choice([1, 1, 3, 10])
    return config


# ---- the categories ---------------------------------------------------------------------------


def _mutated_scenario(rng: random.Random) -> tuple[dict[str, Any], list[str]]:
    name = rng.choice(list(presets()))
    config = short_run(rng, copy.deepcopy(presets()[name]))
    changed = []
    for _ in range(rng.choice([1, 1, 1, 2, 3])):
        path = rng.choice(preset_paths()[name])
        try:
            original = get_at(config, path)
        except (KeyError, IndexError, TypeError):
            continue  # an earlier change replaced a table on the way
        value = hostile(rng, original, run_length=path[-1] in RUN_LENGTH_KEYS)
        set_at(config, path, value)
        changed.append(f"{dotted(path)}={show(value, 80)}")
    if rng.random() < 0.15:  # a run setting, more often than one leaf among ~100 would be
        key = rng.choice(list(RUN_SETTINGS))
        value = hostile(rng, config[key])
        config[key] = value
        changed.append(f"{key}={show(value, 80)}")
    return config, changed


def scenario_value(rng: random.Random) -> Case:
    config, changed = _mutated_scenario(rng)
    target, run = rng.choice([
        ("nhwmm.simulate", lambda: nhwmm.simulate(config)),
        ("nhwmm.simulate", lambda: nhwmm.simulate(config)),
        ("nhwmm.Scenario", lambda: nhwmm.Scenario(config).to_dict()),
        ("_core.resolve_scenario", lambda: _core.resolve_scenario(config)),
        ("_core.simulate", lambda: _core.simulate(config)),
    ])
    return Case("scenario_value", target, "; ".join(changed), run)


def scenario_unknown_key(rng: random.Random) -> Case:
    name = rng.choice(list(presets()))
    config = short_run(rng, copy.deepcopy(presets()[name]))
    tables = [p for p in preset_paths()[name] if isinstance(get_at(config, p), dict)] + [()]
    where = rng.choice(tables)
    key = rng.choice(["mas", "unknown", "", " ", "a.b", "0", "élan", "x" * 300, "__class__"])
    get_at(config, where)[key] = hostile(rng, 1.0)
    return Case("scenario_unknown_key", "nhwmm.simulate",
                f"{dotted((*where, key))} added", lambda: nhwmm.simulate(config))


def scenario_structure(rng: random.Random) -> Case:
    name = rng.choice(list(presets()))
    config = short_run(rng, copy.deepcopy(presets()[name]))
    tables = [p for p in preset_paths()[name] if isinstance(get_at(config, p), (dict, list))]
    path = rng.choice(tables)
    action = rng.choice(["delete", "replace", "agents"])
    if action == "delete":
        node = get_at(config, path[:-1])
        del node[path[-1]]
        detail = f"{dotted(path)} deleted"
    elif action == "replace":
        value = rng.choice([[1, 2], 5.0, "table", [], {}, [{}] * 3, None, deep(rng)])
        set_at(config, path, value)
        detail = f"{dotted(path)}={show(value, 80)}"
    else:
        agents = config["agents"]
        n = rng.choice([0, 1, 2, 5, 40])
        value = [copy.deepcopy(agents[i % len(agents)]) for i in range(n)]
        for a in value:
            a["grasp"] = [rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3)]
        config["agents"] = value
        detail = f"{n} agents with random grasps"
    return Case("scenario_structure", "nhwmm.simulate", detail, lambda: nhwmm.simulate(config))


def scenario_replace(rng: random.Random) -> Case:
    name = rng.choice(list(presets()))
    scenario = nhwmm.Scenario(short_run(rng, copy.deepcopy(presets()[name])))
    path = rng.choice(preset_paths()[name])
    key: Any = rng.choice([
        dotted(path), dotted(path), dotted(path), "agents.99.elbow", "agents.x.grasp",
        "agents.-1.grasp", "", "a..b", ".", "duration.x", "payload.mass.x", 1, None, (1, 2), 1.5,
        b"dt",
    ])
    value = hostile(rng, get_at(presets()[name], path) if key == dotted(path) else 1.0,
                    run_length=path[-1] in RUN_LENGTH_KEYS)
    if rng.random() < 0.5:
        run = lambda: nhwmm.simulate(scenario.replace({key: value}))  # noqa: E731
        target = "nhwmm.simulate(Scenario.replace)"
    else:
        run = lambda: scenario.replace({key: value}).to_dict()  # noqa: E731
        target = "Scenario.replace"
    return Case("scenario_replace", target, f"replace({{{show(key)}: {show(value, 80)}}})", run)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        if isinstance(v, float) and math.isnan(v):
            return "nan"
        if isinstance(v, float) and math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f'"{k}" = {_toml_value(x)}' for k, x in v.items()) + "}"
    return '"unrepresentable"'


def to_toml(config: dict[str, Any]) -> str:
    """A scenario dict as TOML (every table inline: enough for the fuzz)."""
    return "".join(f'"{k}" = {_toml_value(v)}\n' for k, v in config.items())


def _toml_representable(rng: random.Random, original: Any) -> Any:
    return rng.choice([math.nan, math.inf, -1.0, 0, 10**18, 1e308, "abc", True, [], [1.0] * 7,
                       {"a": 1}, [math.nan, 0.0], original])


def toml_file(rng: random.Random) -> Case:
    name = rng.choice(list(presets()))
    config = short_run(rng, copy.deepcopy(presets()[name]))
    path = rng.choice(preset_paths()[name])
    folder = Path(tempfile.mkdtemp(prefix="nhwmm-fuzz-"))
    file = folder / "scenario.toml"
    kind = rng.choice(["value", "value", "malformed", "binary", "non_utf8", "deep_array",
                       "deep_table", "huge", "empty", "directory", "device", "fifo", "symlink",
                       "bom", "nul"])
    detail = kind
    if kind == "value":
        value = _toml_representable(rng, get_at(config, path))
        set_at(config, path, value)
        file.write_text(to_toml(config), encoding="utf-8")
        detail = f"value {dotted(path)}={show(value, 60)}"
    elif kind == "malformed":
        text = to_toml(config)
        cut = rng.randrange(len(text))
        junk = rng.choice(["[", "]", "=", '"', "\n[[agents]]\n", "{", "\\u", "'''",
                           "x = 1\nx = 2\n"])
        file.write_text(text[:cut] + junk + text[cut:], encoding="utf-8")
        detail = f"malformed at {cut}: {junk!r}"
    elif kind == "binary":
        file.write_bytes(bytes(rng.randrange(256) for _ in range(rng.choice([1, 100, 5000]))))
    elif kind == "non_utf8":
        file.write_bytes(b'duration = 0.01\nname = "' + bytes([rng.choice([0xff, 0xc3, 0x80])])
                         + b'"\n')
    elif kind == "deep_array":
        d = rng.choice([60, 100, 600, 3000])
        file.write_text("duration = 0.01\ndt = " + "[" * d + "1.0" + "]" * d + "\n")
        detail = f"array {d} deep"
    elif kind == "deep_table":
        d = rng.choice([60, 100, 600])
        file.write_text("x = " + "{a = " * d + "1" + "}" * d + "\n")
        detail = f"inline table {d} deep"
    elif kind == "huge":
        with open(file, "w", encoding="utf-8") as f:
            f.write("duration = 0.01\n")
            line = "# " + "x" * 1000 + "\n"
            for _ in range(17 * 1024):
                f.write(line)
        detail = "17 MB of comments"
    elif kind == "empty":
        file.write_text("duration = 0.01\n" if rng.random() < 0.7 else "")
        if file.stat().st_size == 0:
            return Case("toml_file", "Scenario.from_toml", "empty file",
                        lambda: nhwmm.Scenario.from_toml(file).to_dict(), cleanup=[_rm(folder)])
    elif kind == "directory":
        file = folder
    elif kind == "device":
        file = Path(rng.choice(["/dev/zero", "/dev/null", "/dev/urandom"]))
        detail = str(file)
    elif kind == "fifo":
        os.mkfifo(file)
    elif kind == "symlink":
        os.symlink("/dev/zero", file)
    elif kind == "bom":
        file.write_bytes(b"\xef\xbb\xbfduration = 0.01\n")
    else:
        file.write_bytes(b"duration = 0.01\x00\n")
    arg: Any = str(file) if rng.random() < 0.5 else file
    target, run = rng.choice([
        ("nhwmm.simulate", lambda: nhwmm.simulate(arg)),
        ("Scenario.from_toml", lambda: nhwmm.Scenario.from_toml(arg).to_dict()),
    ])
    return Case("toml_file", target, f"{detail} ({file})", run, cleanup=[_rm(folder)])


def _rm(folder: Path) -> Callable[[], None]:
    def remove() -> None:
        import shutil
        shutil.rmtree(folder, ignore_errors=True)
    return remove


def wmm_method(rng: random.Random) -> Case:
    methods = wmm_methods()
    name = rng.choice(sorted(methods))
    params = [p for p in methods[name]]
    args = {p: valid_arg(p, rng) for p in params}
    allow: tuple[type[BaseException], ...] = ()
    bad = rng.sample(params, k=min(len(params), rng.choice([1, 1, 2]))) if params else []
    for p in bad:
        if p in SCALAR_ARGS:
            args[p] = hostile(rng, SCALAR_ARGS[p])
            allow = _scalar_allow(args[p])
        else:
            args[p] = hostile_array(rng, args[p]) if rng.random() < 0.7 else hostile(rng, args[p])
    wmm = nhwmm.Wmm(_random_params(rng))
    return Case("wmm_method", f"Wmm.{name}", show(args), lambda: getattr(wmm, name)(**args),
                allow)


def _scalar_allow(x: Any) -> tuple[type[BaseException], ...]:
    """What a float parameter of a function signature (``psi``, ``dt``, ``elbow``) may raise
    besides the project's errors, as any Python function does (``math.sin("x")``,
    ``math.sin(10**400)``): TypeError for a value that is no real number, OverflowError for an
    integer beyond the float range."""
    if not _is_real_number(x):
        return (TypeError,)
    if isinstance(x, int):
        try:
            float(x)
        except OverflowError:
            return (OverflowError,)
    return ()


def _is_real_number(x: Any) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)


def _random_params(rng: random.Random) -> nhwmm.WmmParams:
    """Valid WmmParams, a field or two scaled by at most 3x."""
    fields = nhwmm.WmmParams().to_dict()
    for f in rng.sample(sorted(fields), k=rng.choice([0, 0, 1, 2])):
        fields[f] *= rng.uniform(0.3, 3.0)
    try:
        return nhwmm.WmmParams(**fields)
    except nhwmm.NhwmmError:
        return nhwmm.WmmParams()


def wmm_params(rng: random.Random) -> Case:
    fields = nhwmm.WmmParams.field_names()
    name = rng.choice(fields + ["link3_mass"])
    value = hostile(rng, nhwmm.WmmParams().to_dict().get(name, 1.0))
    q = valid_arg("q", rng)

    def run() -> Any:
        p = nhwmm.WmmParams(**{name: value}) if rng.random() < 0.5 else \
            nhwmm.WmmParams().replace(**{name: value})
        return nhwmm.Wmm(p).mass_matrix(q), p.to_dict()
    return Case("wmm_params", "WmmParams", f"{name}={show(value)}", run)


def controller(rng: random.Random) -> Case:
    gains = dict(single_template()["control"])
    detail = []
    allow: tuple[type[BaseException], ...] = ()
    dt: Any = 1e-3
    if rng.random() < 0.5:
        key = rng.choice(sorted(gains) + ["unknown_gain"])
        gains[key] = hostile(rng, gains.get(key, 1.0))
        detail.append(f"gains.{key}={show(gains[key], 80)}")
    elif rng.random() < 0.3:
        dt = hostile(rng, 1e-3)
        allow = _scalar_allow(dt)
        detail.append(f"dt={show(dt)}")
    args = {p: valid_arg(p, rng) for p in ("q", "nu", "ee_force", "wrist_force")}
    args["ee"] = np.array([[0.4, 0.1, 0.0], [0.2, 0.0, 0.0]])
    args["base"] = np.array([[0.0, 0.1, 0.0], [0.5, 0.0, 0.0]])
    if rng.random() < 0.6:
        k = rng.choice(sorted(args))
        args[k] = hostile_array(rng, args[k]) if rng.random() < 0.7 else hostile(rng, args[k])
        detail.append(f"{k}={show(args[k], 80)}")

    def run() -> Any:
        c = nhwmm.AgentController(_random_params(rng), gains=gains, dt=dt)
        out = [c.control(**args) for _ in range(3)]
        c.reset()
        return out
    return Case("controller", "AgentController", "; ".join(detail) or "valid", run, allow)


def grasp(rng: random.Random) -> Case:
    n = rng.choice([2, 3, 4, 7, 20, 20, 300])
    angles = sorted(rng.uniform(0, 2 * math.pi) for _ in range(n))
    grasps: Any = np.array([[0.3 * math.cos(a), 0.3 * math.sin(a)] for a in angles])
    forces: Any = np.array([[rng.uniform(-5, 5), rng.uniform(-5, 5)] for _ in range(n)])
    psi: Any = rng.uniform(-3, 3)
    allow: tuple[type[BaseException], ...] = ()
    which = rng.choice(["grasps", "grasps", "forces", "psi", "size", "none"])
    if which == "grasps":
        grasps = hostile_array(rng, grasps) if rng.random() < 0.7 else hostile(rng, grasps)
    elif which == "forces":
        forces = hostile_array(rng, forces) if rng.random() < 0.7 else hostile(rng, forces)
    elif which == "psi":
        psi = hostile(rng, psi)
        allow = _scalar_allow(psi)
    elif which == "size":
        n = rng.choice([1, 0, 20000])
        grasps = np.array([[0.3 * math.cos(k), 0.3 * math.sin(k)] for k in range(n)]).reshape(n, 2)
        forces = np.zeros((n, 2))
    detail = f"N={n} {which}: grasps={show(grasps, 60)} psi={show(psi)} forces={show(forces, 60)}"
    if rng.random() < 0.5:
        return Case("grasp", "grasp_description", detail,
                    lambda: nhwmm.grasp_description(grasps, psi), allow)
    return Case("grasp", "internal_forces", detail,
                lambda: nhwmm.internal_forces(grasps, psi, forces), allow)


def single(rng: random.Random) -> Case:
    config = copy.deepcopy(single_template())
    config["duration"] = rng.choice([0.003, 0.01, 0.02])
    paths = leaves(config)
    changed = []
    for _ in range(rng.choice([1, 1, 2])):
        path = rng.choice(paths + [("no_such_key",)])
        try:
            original = get_at(config, path) if path != ("no_such_key",) else 1.0
        except (KeyError, IndexError, TypeError):
            continue
        value = hostile(rng, original, run_length=path[-1] in RUN_LENGTH_KEYS)
        set_at(config, path, value)
        changed.append(f"{dotted(path)}={show(value, 80)}")
    if rng.random() < 0.25:
        return Case("single", "_core.simulate_single", "; ".join(changed),
                    lambda: _core.simulate_single(config))
    return Case("single", "nhwmm.simulate_single", "; ".join(changed),
                lambda: nhwmm.simulate_single(**config))


def many(rng: random.Random) -> Case:
    configs: list[Any] = []
    details = []
    for _ in range(rng.choice([1, 2, 3])):
        if rng.random() < 0.5:
            config, changed = _mutated_scenario(rng)
            details.append("; ".join(changed))
        else:
            config = short_run(rng, copy.deepcopy(presets()[rng.choice(list(presets()))]))
            details.append("valid")
        configs.append(config)
    threads: Any = rng.choice([None, None, None, 1, 2, 0, -1, 10**400, 100000, 1025, "x", 2.5,
                               True, np.int64(2)])
    return Case("many", "nhwmm.simulate_many", f"threads={show(threads)}; " + " | ".join(details),
                lambda: nhwmm.simulate_many(configs, threads=threads))


def cli(rng: random.Random) -> Case:
    """A command line, run in-process (``nhwmm.cli.main``) in a temporary folder."""
    folder = Path(tempfile.mkdtemp(prefix="nhwmm-fuzz-cli-"))
    target = rng.choice(["case1", "case2", "formation", "paper", "single", "toml"])
    argv: list[str] = ["single"] if target == "single" else ["run", target]
    if target == "toml":
        file = folder / "s.toml"
        config = short_run(rng, copy.deepcopy(presets()["case1"]))
        path = rng.choice(preset_paths()["case1"])
        set_at(config, path, _toml_representable(rng, get_at(config, path)))
        file.write_text(to_toml(config), encoding="utf-8")
        argv[1] = str(file)
    options = {
        "--duration": rng.choice(["0.01", "0.01", "0.02", "-1", "0", "nan", "inf", "1e400", "x",
                                  "1e9"]),
        "--record-every": rng.choice(["1", "5", "0", "-3", "1" * 400, "x", "2.5"]),
        "--agents": rng.choice(["3", "-1", "0", "1", "9" * 400, "x", "4"]),
        "--out": rng.choice([str(folder / "out"), str(folder / "out" / "a b"), "/proc/nope",
                             "/dev/null/x", str(folder / "out")]),
    }
    for opt, value in options.items():
        if opt == "--agents" and target != "formation":
            continue
        if opt == "--duration" or rng.random() < 0.4:
            argv += [opt, value]
    if rng.random() < 0.6:
        leaf = rng.choice(preset_paths()["case1"] if target != "single"
                          else leaves(single_template()))
        text = rng.choice(["nan", "Infinity", "-1", "0", "1" * 400, "[[[[[[[[1]]]]]]]]",
                           "[" * 5000 + "]" * 5000, '"x"', "null", "true", "{}", "1e999",
                           "1" * 5000, "a/b c"])
        key = rng.choice([dotted(leaf), "name", "no.such.key", "", "agents.9.elbow"])
        if key in RUN_LENGTH_KEYS:
            key = "name"
        argv += ["--set", f"{key}={text}"]
    if "--out" not in argv:
        argv += ["--out", str(folder / "out")]
    argv.append("--no-animation")

    def run() -> Any:
        from nhwmm.cli import main
        cwd = os.getcwd()
        os.chdir(folder)
        try:
            return main(argv)
        except SystemExit as e:  # argparse: a usage error is exit 2
            return e.code
        finally:
            os.chdir(cwd)
    return Case("cli", "nhwmm " + " ".join(a[:40] for a in argv[:2]), show(argv, 400), run,
                cli=True, cleanup=[_rm(folder)])


CATEGORIES: list[tuple[Callable[[random.Random], Case], int]] = [
    (scenario_value, 26),
    (scenario_unknown_key, 4),
    (scenario_structure, 5),
    (scenario_replace, 8),
    (toml_file, 9),
    (wmm_method, 12),
    (wmm_params, 5),
    (controller, 9),
    (grasp, 8),
    (single, 9),
    (many, 4),
    (cli, 1),
]
"""Each category's builder and weight (cases per 100)."""


def make_case(seed: int, index: int) -> Case:
    """Case ``index`` of the corpus of ``seed``: a pure function of both."""
    rng = random.Random(f"nhwmm-fuzz:{seed}:{index}")
    builders, weights = zip(*CATEGORIES)
    builder = rng.choices(builders, weights=weights)[0]
    return builder(rng)


def cli_exit_codes() -> set[int]:
    from nhwmm import cli as c
    return {c.EXIT_OK, c.EXIT_BAD_INPUT, c.EXIT_DIVERGED, c.EXIT_OUT_OF_MEMORY,
            getattr(c, "EXIT_INTERRUPTED", 130), getattr(c, "EXIT_RUNS_FAILED", 5)}
