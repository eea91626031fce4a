"""The README's Python and TOML examples run as written."""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib

import nhwmm

README = Path(__file__).resolve().parents[1] / "README.md"


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)


def test_python_example_runs(tmp_path, monkeypatch) -> None:
    matplotlib.use("Agg")
    monkeypatch.chdir(tmp_path)
    (code,) = _blocks("python")
    namespace: dict = {}
    exec(compile(code, str(README), "exec"), namespace)
    assert namespace["M"].shape == (7, 7)
    assert (tmp_path / "case1.npz").is_file()
    assert len(namespace["results"]) == 2


def test_toml_example_is_a_valid_scenario(tmp_path) -> None:
    (toml,) = _blocks("toml")
    path = tmp_path / "scenario.toml"
    path.write_text(toml, encoding="utf-8")
    s = nhwmm.Scenario.from_toml(path)
    assert s.duration == 10.0
    d = s.to_dict()
    assert d["payload"]["estimated_mass"] == 1.5
    assert d["control"]["null_space"] == "paper"
    assert d["control"]["force_feedforward"] == "measured"
    assert d["control"]["internal_force"] == [-8.0]
