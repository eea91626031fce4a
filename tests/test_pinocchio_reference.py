"""Cross-check nhwmm's dynamics against the independent Pinocchio model.

``reference_pinocchio`` builds the same planar wheeled mobile manipulator as a
Pinocchio kinematic tree (configuration vector identical to nhwmm's ``q``).
These tests compare, over hundreds of random states and four parameter sets
(defaults, two randomized sets, and the defaults with the centre of mass behind
the wheel axle, ``cm_offset < 0``):

1. the joint-space mass matrix ``M(q)`` and bias forces ``V(q, qdot)``;
2. the reduced (constrained) quantities ``S^T M S`` and
   ``S^T (M Sdot nu + V(q, S nu))``, with ``S`` from nhwmm and ``Sdot`` by
   central finite differences of nhwmm's ``null_space_basis`` along
   ``qdot = S nu``; plus independent kinematic checks that ``S`` spans exactly
   the rolling-without-slipping velocities and annihilates ``pfaffian(q)``;
3. end-effector position and reduced Jacobian ``J = J_q S``;
4. kinetic energy;
5. (reference self-test) invariance of ``M``, ``V`` to the out-of-plane
   inertia components that a planar mechanism cannot feel;
6. guards showing the comparisons fail for a 1 % parameter error, so they are
   not vacuous.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pinocchio")

import nhwmm  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import reference_pinocchio as ref  # noqa: E402

N_STATES = 200
TOL = 1e-10
TOL_FD = 1e-6
FD_STEP = 1e-6


def _random_params(seed):
    """Each default scaled by a factor in [0.5, 2], redrawn until each link CM
    lies on its link and the wheel inertia is physically consistent
    (spin inertia <= 2 * diametral inertia)."""
    rng = np.random.default_rng(seed)
    while True:
        p = {k: v * rng.uniform(0.5, 2.0) for k, v in ref.DEFAULT_PARAMS.items()}
        if (
            p["link1_com"] < p["link1_length"]
            and p["link2_com"] < p["link2_length"]
            and p["wheel_spin_inertia"] <= 2.0 * p["wheel_diam_inertia"]
        ):
            return p


PARAM_SETS = {
    "default": dict(ref.DEFAULT_PARAMS),
    "random_a": _random_params(101),
    "random_b": _random_params(202),
    # the centre of mass behind the wheel axle (cm_offset < 0), common on real bases
    "cm_behind_axle": {**ref.DEFAULT_PARAMS, "cm_offset": -0.08},
}


class Case:
    """One parameter set: the nhwmm model and the Pinocchio reference."""

    def __init__(self, params):
        self.params = params
        self.wmm = nhwmm.Wmm(nhwmm.WmmParams(**params))
        self.model, self.data = ref.build_model(params)


@pytest.fixture(scope="module", params=list(PARAM_SETS))
def case(request):
    return Case(PARAM_SETS[request.param])


def _states(seed, n=N_STATES):
    """Random (q, qdot): positions in [-2, 2], angles in [-pi, pi],
    velocities standard normal."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = np.concatenate([rng.uniform(-2.0, 2.0, 2), rng.uniform(-np.pi, np.pi, 5)])
        yield q, rng.standard_normal(7)


def _matrix_error(m, m_ref):
    """Largest of two relative errors of a symmetric positive definite matrix:
    Frobenius norm relative to ``|m_ref|_F``, and the entrywise error relative
    to ``sqrt(m_ref_ii m_ref_jj)`` (the positive-definiteness bound on
    ``|m_ij|``), which is unit-independent and so also resolves the tiny wheel
    entries."""
    diff = m - m_ref
    frobenius = np.linalg.norm(diff) / np.linalg.norm(m_ref)
    inv_sqrt_diag = 1.0 / np.sqrt(np.diag(m_ref))
    scaled = np.abs(inv_sqrt_diag[:, None] * diff * inv_sqrt_diag[None, :]).max()
    return max(frobenius, scaled)


def _quadratic_vector_error(v, v_ref, m_ref, rate):
    """Relative error of a vector quadratic in a velocity ``rate`` (bias
    forces). Relative to ``|v_ref|``; the floor ``1e-6 |M|_F |rate|^2`` (about
    ten times below the smallest ``|v_ref|`` seen over random states) only
    keeps near-degenerate states from dividing by ~0."""
    scale = max(np.linalg.norm(v_ref), 1e-6 * np.linalg.norm(m_ref) * (rate @ rate))
    return np.linalg.norm(v - v_ref) / scale


def _mass_matrix_error(wmm, model, data, q):
    return _matrix_error(wmm.mass_matrix(q), ref.mass_matrix(model, data, q))


def _bias_error(wmm, model, data, q, qdot):
    return _quadratic_vector_error(
        wmm.bias_forces(q, qdot),
        ref.bias_forces(model, data, q, qdot),
        ref.mass_matrix(model, data, q),
        qdot,
    )


def _ee_position_error(wmm, model, data, q):
    return np.abs(wmm.ee_position(q) - ref.ee_position(model, data, q)).max()


def _contact_jacobian(case, q, basis):
    """Contact-point velocities (4 rows: right x, y, left x, y) produced by each
    column of ``basis`` used as ``qdot``; linear in ``qdot``."""
    columns = [
        ref.contact_point_velocities(
            case.model, case.data, q, basis[:, k], case.params["wheel_radius"]
        )[:, :2].ravel()
        for k in range(basis.shape[1])
    ]
    return np.array(columns).T


def test_default_params_agree():
    params = nhwmm.WmmParams()
    for name, value in ref.DEFAULT_PARAMS.items():
        assert getattr(params, name) == pytest.approx(value, rel=1e-15), name


def test_params_round_trip():
    params = nhwmm.WmmParams(**PARAM_SETS["random_a"])
    for name, value in PARAM_SETS["random_a"].items():
        assert getattr(params, name) == pytest.approx(value, rel=1e-15), name
    partial = nhwmm.WmmParams(link2_mass=3.0)
    assert partial.link2_mass == 3.0
    assert partial.base_mass == ref.DEFAULT_PARAMS["base_mass"]


def test_mass_matrix(case):
    worst = max(_mass_matrix_error(case.wmm, case.model, case.data, q) for q, _ in _states(1))
    print(f"worst relative error of M vs Pinocchio: {worst:.1e}")  # shown with pytest -s
    assert worst <= TOL


def test_bias_forces(case):
    worst = max(
        _bias_error(case.wmm, case.model, case.data, q, qdot) for q, qdot in _states(2)
    )
    print(f"worst relative error of V vs Pinocchio: {worst:.1e}")  # shown with pytest -s
    assert worst <= TOL


def test_null_space_is_rolling_without_slipping(case):
    """``S`` has rank 4, ``A S = 0`` with ``rank A = 3``, and every ``qdot = S nu``
    leaves both wheel contact points at rest (Pinocchio kinematics). Since the
    contact velocities have rank 3 in ``qdot``, range(S) is then exactly the
    set of admissible velocities, and null(A) equals it."""
    for q, _ in _states(3, n=50):
        s = case.wmm.null_space_basis(q)
        a = case.wmm.pfaffian(q)
        assert s.shape == (7, 4) and a.shape == (3, 7)
        assert np.linalg.matrix_rank(s) == 4
        assert np.linalg.matrix_rank(a) == 3
        assert np.abs(a @ s).max() <= TOL * np.linalg.norm(a) * np.linalg.norm(s)
        assert np.linalg.matrix_rank(_contact_jacobian(case, q, np.eye(7))) == 3
        contact = _contact_jacobian(case, q, s)
        assert np.abs(contact).max() <= TOL * np.linalg.norm(s)


def test_reduced_mass_matrix(case):
    worst = 0.0
    for q, _ in _states(4):
        s = case.wmm.null_space_basis(q)
        m_red_ref = s.T @ ref.mass_matrix(case.model, case.data, q) @ s
        worst = max(worst, _matrix_error(case.wmm.reduced_mass_matrix(q), m_red_ref))
    assert worst <= TOL


def test_reduced_bias(case):
    rng = np.random.default_rng(5)
    worst = 0.0
    for q, _ in _states(6):
        s = case.wmm.null_space_basis(q)
        nu = rng.standard_normal(4)
        qdot = s @ nu
        s_dot = (
            case.wmm.null_space_basis(q + FD_STEP * qdot)
            - case.wmm.null_space_basis(q - FD_STEP * qdot)
        ) / (2.0 * FD_STEP)
        m = ref.mass_matrix(case.model, case.data, q)
        b_ref = s.T @ (m @ s_dot @ nu + ref.bias_forces(case.model, case.data, q, qdot))
        worst = max(
            worst,
            _quadratic_vector_error(case.wmm.reduced_bias(q, nu), b_ref, s.T @ m @ s, nu),
        )
    assert worst <= TOL_FD


def test_ee_position(case):
    worst = max(_ee_position_error(case.wmm, case.model, case.data, q) for q, _ in _states(7))
    assert worst <= 1e-12


def test_ee_position_at_zero(case):
    p = case.params
    expected = [p["mount_offset"] + p["link1_length"] + p["link2_length"], 0.0]
    np.testing.assert_allclose(case.wmm.ee_position(np.zeros(7)), expected, rtol=0, atol=1e-12)


def test_ee_jacobian(case):
    worst = 0.0
    for q, _ in _states(8):
        j_ref = ref.ee_jacobian_q(case.model, case.data, q) @ case.wmm.null_space_basis(q)
        worst = max(worst, np.abs(case.wmm.ee_jacobian(q) - j_ref).max())
    assert worst <= TOL


def test_kinetic_energy(case):
    rng = np.random.default_rng(9)
    for q, qdot in _states(10):
        energy = ref.kinetic_energy(case.model, case.data, q, qdot)
        assert abs(0.5 * qdot @ case.wmm.mass_matrix(q) @ qdot - energy) <= TOL * energy
        nu = rng.standard_normal(4)
        energy_red = ref.kinetic_energy(
            case.model, case.data, q, case.wmm.null_space_basis(q) @ nu
        )
        assert abs(case.wmm.kinetic_energy(q, nu) - energy_red) <= TOL * energy_red


@pytest.mark.parametrize("name", list(PARAM_SETS))
def test_reference_ignores_out_of_plane_inertia(name):
    """Reference self-test: randomizing the roll/pitch inertias, products of
    inertia and CM heights of the base and links changes the Pinocchio model
    but neither M nor V."""
    params = PARAM_SETS[name]
    model, data = ref.build_model(params)
    for seed in (1, 2):
        rng = np.random.default_rng(seed)
        model_oop, data_oop = ref.build_model(params, out_of_plane_rng=rng)
        base, link1, link2 = (model.getJointId(j) for j in ("base_yaw", "arm_1", "arm_2"))
        for joint in (base, link1, link2):
            changed = model_oop.inertias[joint].matrix() - model.inertias[joint].matrix()
            assert np.abs(changed).max() > 1e-3
        for q, qdot in _states(11, n=50):
            m = ref.mass_matrix(model, data, q)
            m_oop = ref.mass_matrix(model_oop, data_oop, q)
            assert _matrix_error(m_oop, m) <= 1e-13
            v = ref.bias_forces(model, data, q, qdot)
            v_oop = ref.bias_forces(model_oop, data_oop, q, qdot)
            assert _quadratic_vector_error(v_oop, v, m, qdot) <= 1e-13


@pytest.mark.parametrize(
    "perturbed, checks",
    [
        ("link2_mass", ("M", "V")),
        ("cm_offset", ("M", "V")),
        ("wheel_spin_inertia", ("M",)),
        ("mount_offset", ("M", "V", "ee")),
        ("link2_length", ("ee",)),
    ],
)
def test_comparison_detects_one_percent_error(perturbed, checks):
    """Guard: nhwmm built with one parameter 1 % off must fail the same
    comparisons against the unperturbed reference by a wide margin."""
    params = PARAM_SETS["default"]
    model, data = ref.build_model(params)
    wrong = nhwmm.Wmm(nhwmm.WmmParams(**{**params, perturbed: 1.01 * params[perturbed]}))
    states = list(_states(12, n=20))
    errors = {
        "M": max(_mass_matrix_error(wrong, model, data, q) for q, _ in states),
        "V": max(_bias_error(wrong, model, data, q, qdot) for q, qdot in states),
        "ee": max(_ee_position_error(wrong, model, data, q) for q, _ in states),
    }
    for check in checks:
        assert errors[check] > 1e3 * TOL, (check, errors[check])
