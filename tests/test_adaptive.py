"""Case II with adaptation from Python (the physics is tested in the core, sim::adaptation_tests
and sim::sensing_tests): the preset and its TOML switch, the estimates' shapes, named errors for
bad keys, and the sensor and motor tables."""

from __future__ import annotations

import numpy as np
import pytest

import nhwmm
from nhwmm.errors import ConfigError, ParameterError


def test_case2_adaptive_is_a_preset_and_a_switch_of_case2():
    s = nhwmm.paper_case2_adaptive()
    assert s.to_dict()["control"]["adaptation"] == "desired_compensation"
    assert nhwmm.scenarios.paper_case2_adaptive().to_dict() == s.to_dict()
    switched = nhwmm.Scenario({"preset": "case2", "name": "case2_adaptive",
                               "control": {"adaptation": "desired_compensation"}})
    assert switched == s
    r = nhwmm.simulate(s, progress=False)
    m = r["payload_mass_estimate"]
    assert m.shape == (r.n_samples, 2) and r["payload_inertia_estimate"].shape == m.shape
    # core test: 2.0071 kg at 10 s; agents equal to 1.4e-10 kg
    assert abs(m[np.searchsorted(r.t, 10.0), 0] - 2.0) < 0.04
    assert np.max(np.abs(m[:, 0] - m[:, 1])) < 1e-9
    assert r.metrics()["payload_mass_estimate_final"][0] == m[-1, 0]
    fixed = nhwmm.simulate(nhwmm.paper_case2().replace(duration=0.1), progress=False)
    assert np.all(fixed["payload_mass_estimate"] == 1.5)


@pytest.mark.parametrize("change, key", [
    ({"control.adaptation": "kalman"}, "control.adaptation"),
    ({"control.adaptation_gain": [1.0, -1.0]}, "control.adaptation_gain"),
    ({"payload.mass_bounds": [3.0, 4.0]}, "payload.mass_bounds"),
    ({"payload.inertia_bounds": [1.0]}, "payload.inertia_bounds"),
    ({"sensors.sample_period": 0.0015}, "sensors.sample_period"),
    ({"sensors.encoder_noise": -1.0}, "sensors.encoder_noise"),
    ({"sensors.seed": 1.5}, "sensors.seed"),
    ({"motors.torque_limit": [1.0, 2.0]}, "motors.torque_limit"),
    ({"motors.torque_limit": 0.0}, "motors.torque_limit"),
    ({"sensors.noise": 1.0}, "sensors.noise"),
])
def test_bad_adaptation_sensor_and_motor_keys_are_named(change, key):
    with pytest.raises((ConfigError, ParameterError), match=key.replace(".", r"\.")):
        nhwmm.paper_case2_adaptive().replace(change)


def test_sensor_noise_is_seeded_and_motor_limits_are_recorded():
    base = nhwmm.paper_case1().replace(duration=0.3)
    noisy = base.replace({"sensors.wrist_force_noise": 0.1, "sensors.seed": 5})
    a, b = (nhwmm.simulate(noisy, progress=False) for _ in range(2))
    assert np.array_equal(a.q, b.q)
    assert not np.array_equal(a.q, nhwmm.simulate(base, progress=False).q)
    assert "saturated" not in a.signals
    limited = nhwmm.simulate(base.replace({"motors.torque_limit": 1.0}), progress=False)
    assert limited["saturated"].shape == limited.tau.shape
    assert np.all(np.abs(limited.tau) <= 1.0)
    assert np.array_equal(limited.tau, np.clip(limited["tau_commanded"], -1.0, 1.0))
    assert limited["saturated"].any()
