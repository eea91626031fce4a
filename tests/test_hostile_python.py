"""Hostile inputs to the Python layer: each is refused quickly with a documented error."""

import pytest

import nhwmm
from nhwmm.errors import ConfigError


def test_a_deeply_dotted_key_is_refused_before_parsing(tmp_path, monkeypatch):
    # tomllib takes time quadratic in a key's parts (100,000 parts ran for minutes, 20,000 for
    # 4 s), so the depth is found by a linear scan of the text before tomllib sees it: here
    # tomllib must not be called at all
    import nhwmm.scenarios

    def parsed(*_: object) -> None:
        raise AssertionError("tomllib parsed a file the scan should have refused")

    monkeypatch.setattr(nhwmm.scenarios.tomllib, "loads", parsed)
    path = tmp_path / "d.toml"
    path.write_text("a" + ".a" * 20000 + " = 1\n")
    with pytest.raises(ConfigError, match="nested more than 64 levels deep"):
        nhwmm.Scenario.from_toml(path)
    header = tmp_path / "h.toml"
    header.write_text("[" + "a." * 60000 + "a]\nx = 1\n")
    with pytest.raises(ConfigError, match="nested more than 64 levels deep"):
        nhwmm.Scenario.from_toml(header)


def test_dots_in_strings_and_comments_are_not_keys(tmp_path):
    dots = ".".join(["a"] * 100)
    path = tmp_path / "s.toml"
    path.write_text(f'preset = "case1"\nname = "{dots}"  # {dots}\n'
                    f"# {dots} = 1\n")
    assert nhwmm.Scenario.from_toml(path).name == dots


def test_a_deeply_dotted_replace_is_refused_before_walking_it():
    # refused by its count of parts before the walk (which took 70 s at 100,000 parts)
    with pytest.raises(ConfigError, match=r"nested more than 64 levels deep \(100001 dotted parts\)"):
        nhwmm.paper_case1().replace({"a" + ".a" * 100000: 1})


def test_a_deeply_dotted_set_option_is_refused_before_walking_it():
    from nhwmm.cli import _nested

    with pytest.raises(ConfigError,
                       match=r"--set a.a.*nested more than 64 levels deep \(100001 dotted parts\)"):
        _nested({"a" + ".a" * 100000: 1})


def test_samples_refuse_a_fifo_without_blocking(tmp_path):
    import os
    import threading

    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    raised: list[BaseException] = []

    def read() -> None:
        try:
            nhwmm.trajectories.samples(str(fifo))
        except BaseException as e:  # noqa: BLE001 - handed to the test's thread
            raised.append(e)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    reader.join(10.0)
    if reader.is_alive():
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))  # lets the reader go
        reader.join(10.0)
        pytest.fail("samples() blocked on a FIFO without a writer")
    assert len(raised) == 1 and isinstance(raised[0], ConfigError)
    assert "not a regular file" in str(raised[0])
    with pytest.raises(ConfigError, match="not a regular file"):
        nhwmm.trajectories.samples(tmp_path)


@pytest.fixture(scope="module")
def short_result():
    return nhwmm.simulate(nhwmm.paper_case1().replace(duration=0.05))


def _members(path):
    import zipfile

    with zipfile.ZipFile(path) as z:
        return {i.filename: z.read(i.filename) for i in z.infolist()}


def test_load_npz_refuses_damaged_compressed_data(tmp_path, short_result):
    import zipfile

    good = short_result.save_npz(tmp_path / "good.npz")
    raw = bytearray(good.read_bytes())
    with zipfile.ZipFile(good) as z:
        info = z.getinfo("q.npy")
    start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra)
    for k in range(start + 10, start + min(info.compress_size, 400), 7):
        raw[k] ^= 0xFF
    flipped = tmp_path / "flipped.npz"
    flipped.write_bytes(bytes(raw))
    with pytest.raises(ConfigError, match="flipped.npz"):
        nhwmm.Result.load_npz(flipped)
    cut = tmp_path / "cut.npz"
    with zipfile.ZipFile(cut, "w") as out:
        for name, data in _members(good).items():
            out.writestr(name, data, compress_type=zipfile.ZIP_DEFLATED)
    raw = bytearray(cut.read_bytes())
    with zipfile.ZipFile(cut) as z:
        info = z.getinfo("q.npy")
    start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra)
    raw[start + info.compress_size // 2: start + info.compress_size] = b"\0" * (
        info.compress_size - info.compress_size // 2)
    cut.write_bytes(bytes(raw))
    with pytest.raises(ConfigError, match="cut.npz"):
        nhwmm.Result.load_npz(cut)


def test_load_npz_refuses_a_deeply_nested_header(tmp_path):
    import numpy as np

    path = tmp_path / "deep.npz"
    text = '{"meta": ' + "[" * 100000 + "]" * 100000 + ', "error": null, "wall_time": null}'
    np.savez(path, __meta__=np.array(text), t=np.zeros(3))
    with pytest.raises(ConfigError, match="deep.npz.*nests too deep"):
        nhwmm.Result.load_npz(path)


def test_load_npz_refuses_missing_or_misshapen_signals(tmp_path, short_result):
    import numpy as np

    good = short_result.save_npz(tmp_path / "good.npz")
    with np.load(good) as data:
        meta = data["__meta__"]
        signals = {k: data[k] for k in data.files if k != "__meta__"}
    nhwmm.Result.load_npz(good).to_pandas()
    none = tmp_path / "none.npz"
    np.savez(none, __meta__=meta)
    with pytest.raises(ConfigError, match="none.npz.*no signal `t`"):
        nhwmm.Result.load_npz(none)
    short = tmp_path / "short.npz"
    np.savez(short, __meta__=meta, **{**signals, "q": signals["q"][:-1]})
    with pytest.raises(ConfigError, match="short.npz.*signal `q`"):
        nhwmm.Result.load_npz(short)
    agents = tmp_path / "agents.npz"
    np.savez(agents, __meta__=meta, **{**signals, "ee": signals["ee"][:, :1]})
    with pytest.raises(ConfigError, match="agents.npz.*signal `ee`"):
        nhwmm.Result.load_npz(agents)
    text = tmp_path / "text.npz"
    np.savez(text, __meta__=meta, **{**signals, "t": signals["t"].astype(str)})
    with pytest.raises(ConfigError, match="text.npz.*not numeric"):
        nhwmm.Result.load_npz(text)


def test_an_empty_result_tabulates_as_empty_tables(tmp_path):
    collective = nhwmm.Simulation(nhwmm.paper_case1()).result()
    df = collective.to_pandas()
    assert len(df) == 0 and list(df.columns[:3]) == ["t", "agent", "payload_pose_estimate.x"]
    assert list(collective.to_pandas("payload_pose").columns) == ["t", "x", "y", "psi"]
    assert list(collective.to_pandas("internal_force").columns) == [
        "t", "member", "a", "b", "internal_force"]
    paths = collective.to_csv(tmp_path / "c")
    q = (tmp_path / "c" / "q.csv").read_text().splitlines()
    assert q == ["t [s],agent,x [m],y [m],phi [rad],theta_r [rad],theta_l [rad],theta_1 [rad],"
                 "theta_2 [rad]"]
    assert len(paths) == len(collective.signal_names) + 1
    single = nhwmm.Simulation.single().result()
    assert list(single.to_pandas("q").columns) == [
        "t", "agent", "x", "y", "phi", "theta_r", "theta_l", "theta_1", "theta_2"]
    assert len(single.to_pandas()) == 0
    single.to_csv(tmp_path / "s")


@pytest.mark.parametrize("name", ["\U0001F600", 'a"b\\c\n\t\x01\x7f \u00e9 \u4e2d'])
def test_to_toml_round_trips_any_unicode_name(tmp_path, name):
    path = tmp_path / "s.toml"
    nhwmm.paper_case1().replace(name=name).to_toml(path)
    assert nhwmm.Scenario.from_toml(path).name == name


def test_a_lone_surrogate_is_refused_naming_its_key():
    with pytest.raises(ConfigError, match="config key `name`: not Unicode text"):
        nhwmm.paper_case1().replace(name="\ud800")
    from nhwmm.cli import _nested

    with pytest.raises(ConfigError, match="config key `name`: not Unicode text"):
        _nested({"name": "\ud800"})


def test_trajectory_builders_refuse_non_numbers_naming_the_key(tmp_path):
    T = nhwmm.trajectories
    cases = [
        (lambda: T.arc("ab", 1), "reference.center"),
        (lambda: T.arc((0, 0), "x"), "reference.radius"),
        (lambda: T.waypoints([[0, 0], [1]]), "reference.points"),
        (lambda: T.line_sine(heading=[1]), "reference.heading"),
        (lambda: T.line_sine(phase="x"), "reference.phase"),
        (lambda: T.samples([0, 1], ["a", "b"], [0, 1]), "reference.x"),
    ]
    for build, key in cases:
        with pytest.raises(ConfigError, match=key):
            build()


def test_samples_csv_with_a_huge_field_or_a_repeated_column_is_refused(tmp_path):
    big = tmp_path / "big.csv"
    big.write_text("t,x,y\n" + "1" * 200_000 + ",1,1\n")
    with pytest.raises(ConfigError, match="big.csv"):
        nhwmm.trajectories.samples(str(big))
    twice = tmp_path / "twice.csv"
    twice.write_text("t,x,y,t\n0,0,0,5\n1,1,1,6\n")
    with pytest.raises(ConfigError, match="twice.csv: the header names the column t more"):
        nhwmm.trajectories.samples(str(twice))


def test_sweep_axes_that_are_not_mappings_and_huge_counts_are_named():
    from nhwmm.sweep import run_count

    with pytest.raises(ConfigError, match="sweep.samples: expected a mapping"):
        nhwmm.sweep(nhwmm.paper_case1(), samples=["x"], n=1)
    with pytest.raises(ConfigError, match="sweep.grid: expected a mapping"):
        nhwmm.sweep(nhwmm.paper_case1(), grid=[("payload.mass", [1.0])])
    with pytest.raises(ConfigError, match=r"sweep: 1001000 runs .*at most 1000000$"):
        run_count({"a": [1] * 1001, "b": [1] * 1000}, None, None)


def test_a_sweep_file_naming_an_unknown_metric_is_refused_before_running(tmp_path, capsys):
    from nhwmm.cli import main

    f = tmp_path / "s.toml"
    f.write_text('preset = "case1"\nduration = 0.01\n[sweep]\n'
                 'grid = {"payload.estimated_mass" = [1.0]}\nmetrics = ["nope"]\n')
    assert main(["sweep", str(f), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "sweep.metrics: unknown metric 'nope'; known:" in err
    assert "payload_rms_error_after_4s" in err and not (tmp_path / "out").exists()
    f.write_text('preset = "case1"\nduration = 0.01\n[sweep]\n'
                 'grid = {"payload.estimated_mass" = [1.0]}\n'
                 'metrics = ["payload_rms_error_after_4s", "initial_ee_error[1]", "wall_time"]\n')
    assert main(["sweep", str(f), "--out", str(tmp_path / "ok")]) == 0


def test_the_metric_units_table_names_every_metric_of_runs_with_and_without_obstacles():
    # the sweep's metric check and the result displays read the metric names off METRIC_UNITS
    from nhwmm.display import METRIC_UNITS

    plain = nhwmm.simulate(nhwmm.paper_case1().replace(duration=0.01)).metrics()
    scenario = nhwmm.paper_case1().replace(
        duration=0.01, obstacles=[nhwmm.obstacles.circle((5.0, 5.0), 0.1)])
    with_obstacles = nhwmm.simulate(scenario).metrics()
    assert set(plain) <= set(METRIC_UNITS) and set(with_obstacles) <= set(METRIC_UNITS)
    assert set(METRIC_UNITS) <= set(plain) | set(with_obstacles)


def test_advance_to_refuses_a_huge_every_and_a_non_callable_before_stepping():
    from nhwmm.errors import ParameterError

    sim = nhwmm.Simulation(nhwmm.paper_case1())
    with pytest.raises(ParameterError, match="every = 1180591620717411303424: at most"):
        sim.advance_to(0.01, every=2**70)
    with pytest.raises(TypeError, match="callback must be callable"):
        sim.advance_to(0.01, callback=5)
    assert sim.result().n_samples == 0
    assert sim.advance_to(0.01, callback=lambda s: None, every=2**63 - 1)


def test_plan_path_names_an_obstacle_that_is_not_a_table():
    from nhwmm.obstacles import circle, plan_path

    for bad in ([5], ["ab"], [circle((1.0, 1.0), 0.2), None]):
        with pytest.raises(ConfigError, match=rf"obstacles\[{len(bad) - 1}\]: expected an "):
            plan_path((0, 0), (2, 2), bad, 0.3)
    with pytest.raises(ConfigError, match="obstacles: expected a list"):
        plan_path((0, 0), (2, 2), "ab", 0.3)
