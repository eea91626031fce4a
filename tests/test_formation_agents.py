"""The number of agents in configuration: `agents = N` for preset = "formation" (dicts, TOML,
--agents), refused by name elsewhere."""

from __future__ import annotations

import pytest

from nhwmm import Scenario, cli
from nhwmm.cli import EXIT_BAD_INPUT, main
from nhwmm.errors import ConfigError, ScenarioError


class _Stop(Exception):
    pass


def test_formation_takes_agents_as_a_number(tmp_path):
    s = Scenario.from_dict({"preset": "formation", "agents": 5})
    assert s.n_agents == 5 and s == Scenario.from_preset("formation", 5)
    path = tmp_path / "f.toml"
    path.write_text('preset = "formation"\nagents = 4\nduration = 1.0\n')
    assert Scenario.from_toml(path).n_agents == 4
    with pytest.raises(ScenarioError):
        Scenario.from_dict({"preset": "formation", "agents": 1})
    with pytest.raises(ConfigError, match="formation"):
        Scenario.from_dict({"preset": "case1", "agents": 3})
    with pytest.raises(ConfigError, match="agents"):
        Scenario.from_dict({"preset": "formation", "agents": 2.5})


def _scenario_of_run(argv, monkeypatch, tmp_path):
    seen = {}

    def capture(scenario, *args, **kwargs):
        seen["scenario"] = scenario
        raise _Stop
    monkeypatch.setattr(cli, "simulate", capture)
    with pytest.raises(_Stop):
        main([*argv, "--out", str(tmp_path / "out")])
    return seen["scenario"]


def test_agents_option_applies_to_formation_and_formation_files(tmp_path, monkeypatch):
    s = _scenario_of_run(["run", "formation", "--agents", "5"], monkeypatch, tmp_path)
    assert s.n_agents == 5
    assert _scenario_of_run(["run", "formation"], monkeypatch, tmp_path).n_agents == 3
    path = tmp_path / "f.toml"
    path.write_text('preset = "formation"\nagents = 4\nname = "mine"\n')
    s = _scenario_of_run(["run", str(path), "--agents", "6"], monkeypatch, tmp_path)
    assert s.n_agents == 6 and s.name == "mine"


def test_agents_option_is_refused_elsewhere(tmp_path, capsys):
    other = tmp_path / "c.toml"
    other.write_text('preset = "case2"\n')
    for target in ("case1", "case2", "paper", str(other)):
        assert main(["run", target, "--agents", "4", "--out", str(tmp_path / "o")]) \
            == EXIT_BAD_INPUT
        err = capsys.readouterr().err
        assert "--agents applies to `formation`" in err and "Traceback" not in err, err


def test_a_number_of_agents_over_a_resolved_formation_says_why_and_what_to_do():
    # a resolved formation names no preset: replace(agents=4) once said "preset "case1" takes a
    # list of agent tables", a preset nobody gave; the formation of 4 is nhwmm.formation(4)
    import nhwmm

    three = nhwmm.formation(3)
    for attempt in (lambda: three.replace(agents=4),
                    lambda: Scenario.from_dict({**three.to_dict(), "agents": 4})):
        with pytest.raises(ConfigError) as e:
            attempt()
        message = str(e.value)
        assert message.startswith("config key `agents`: ") and "names no preset" in message
        assert "nhwmm.formation(N)" in message and "case1" not in message, message
