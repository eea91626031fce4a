"""Hostile inputs to the Python layer: each is refused quickly with a documented error."""

import time

import pytest

import nhwmm
from nhwmm.errors import ConfigError


def test_a_deeply_dotted_key_is_refused_before_parsing(tmp_path):
    # tomllib takes time quadratic in a key's parts: 100,000 parts ran for minutes, 20,000
    # for 4 s
    path = tmp_path / "d.toml"
    path.write_text("a" + ".a" * 20000 + " = 1\n")
    start = time.monotonic()
    with pytest.raises(ConfigError, match="nested more than 64 levels deep"):
        nhwmm.Scenario.from_toml(path)
    assert time.monotonic() - start < 1.0
    header = tmp_path / "h.toml"
    header.write_text("[" + "a." * 60000 + "a]\nx = 1\n")
    start = time.monotonic()
    with pytest.raises(ConfigError, match="nested more than 64 levels deep"):
        nhwmm.Scenario.from_toml(header)
    assert time.monotonic() - start < 1.0


def test_dots_in_strings_and_comments_are_not_keys(tmp_path):
    dots = ".".join(["a"] * 100)
    path = tmp_path / "s.toml"
    path.write_text(f'preset = "case1"\nname = "{dots}"  # {dots}\n'
                    f"# {dots} = 1\n")
    assert nhwmm.Scenario.from_toml(path).name == dots


def test_a_deeply_dotted_replace_is_refused_before_walking_it():
    start = time.monotonic()
    with pytest.raises(ConfigError, match="nested more than 64 levels deep"):
        nhwmm.paper_case1().replace({"a" + ".a" * 100000: 1})
    assert time.monotonic() - start < 1.0


def test_a_deeply_dotted_set_option_is_refused_before_walking_it():
    from nhwmm.cli import _nested

    start = time.monotonic()
    with pytest.raises(ConfigError, match="--set a.a.*nested more than 64 levels deep"):
        _nested({"a" + ".a" * 100000: 1})
    assert time.monotonic() - start < 1.0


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
