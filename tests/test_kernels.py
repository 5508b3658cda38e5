"""The compiled control-step arithmetic (``envs.kernels``) against the NumPy formulas it replaces:
equal to rounding, on random inputs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from envs import kernels
from envs.modes import FULL_ROTATION, make_mode
from human_prior.metrics import spd_log

actions = arrays(np.float64, 6, elements=st.floats(-1.5, 1.5))  # beyond the box: clipped
seeds = st.integers(0, 2**32 - 1)
FAST = settings(max_examples=60, deadline=None)


def _random_axes(rng: np.random.Generator) -> np.ndarray:
    return Rotation.random(random_state=rng.integers(2**32)).as_matrix()


def _random_spd(rng: np.random.Generator, low: float, high: float) -> np.ndarray:
    axes = _random_axes(rng)
    return (axes * rng.uniform(low, high, 3)) @ axes.T


@FAST
@given(actions, seeds)
def test_residual_stiffness_is_the_formula(action, seed):
    rng = np.random.default_rng(seed)
    prior_eig, prior_axes = rng.uniform(50.0, 5000.0, 3), _random_axes(rng)
    a = np.clip(action, -1.0, 1.0)
    eig, axes = make_mode(
        "residual", residual_parameterization="eigen", beta=1.3, max_rotation=0.6
    ).stiffness(action, prior_eig, prior_axes)
    np.testing.assert_allclose(eig, prior_eig * np.exp(1.3 * a[:3]), rtol=1e-13)
    turned = Rotation.from_rotvec(0.6 * a[3:]).as_matrix() @ prior_axes
    np.testing.assert_allclose(axes, turned, atol=1e-13)
    np.testing.assert_allclose(axes.T @ axes, np.eye(3), atol=1e-13)  # still orthonormal
    eig3, axes3 = make_mode(
        "residual", residual_parameterization="eigen", residual_rotation=False
    ).stiffness(action[:3], prior_eig, prior_axes)
    np.testing.assert_allclose(eig3, prior_eig * np.exp(a[:3]), rtol=1e-13)
    np.testing.assert_array_equal(axes3, prior_axes)


@FAST
@given(actions, seeds)
def test_scratch_and_diagonal_stiffness_are_the_formula(action, seed):
    rng = np.random.default_rng(seed)
    origin = _random_spd(rng, 100.0, 4000.0)
    mode = make_mode("scratch", origin_stiffness=origin, stiffness_range=(30.0, 8000.0))
    a = np.clip(action, -1.0, 1.0)
    eig, axes = mode.stiffness(action)
    log_eig = np.clip(mode.log_centre + mode.range.half_span * a[:3], np.log(30), np.log(8000))
    np.testing.assert_allclose(eig, np.exp(log_eig), rtol=1e-13)
    turned = Rotation.from_rotvec(FULL_ROTATION * a[3:]).as_matrix() @ mode.frame
    np.testing.assert_allclose(axes, turned, atol=1e-13)
    eig_d, axes_d = make_mode("diagonal").stiffness(action[:3])
    middle = 0.5 * np.log(30.0 * 8000.0)
    expected = np.exp(np.clip(middle + 0.5 * np.log(8000 / 30) * a[:3], np.log(30), np.log(8000)))
    np.testing.assert_allclose(eig_d, expected, rtol=1e-13)
    np.testing.assert_array_equal(axes_d, np.eye(3))


@FAST
@given(actions, seeds, st.sampled_from(["prior", "task"]))
def test_log_euclidean_stiffness_is_the_formula(action, seed, frame):
    """``log K = F (F^T log K_hat F + S(a)) F^T`` (the SPD logarithm of the composed matrices);
    eigenvalues descending, axes right-handed."""
    rng = np.random.default_rng(seed)
    prior_eig, prior_axes = np.sort(rng.uniform(50.0, 5000.0, 3))[::-1], _random_axes(rng)
    a = np.clip(action, -1.0, 1.0)
    eig, axes = make_mode("residual", residual_frame=frame, residual_bounds=(1.7, 1.2)).stiffness(
        action, prior_eig, prior_axes
    )
    F = prior_axes if frame == "prior" else np.eye(3)
    S = np.diag(1.7 * a[:3])
    S[0, 1], S[0, 2], S[1, 2] = 1.2 * a[3:]
    S = np.triu(S) + np.triu(S, 1).T
    log_K = F @ (F.T @ spd_log((prior_axes * prior_eig) @ prior_axes.T) @ F + S) @ F.T
    np.testing.assert_allclose(spd_log((axes * eig) @ axes.T), log_K, atol=1e-9)
    assert np.all(np.diff(eig) <= 0.0)
    np.testing.assert_allclose(np.linalg.det(axes), 1.0, atol=1e-12)
    if not a.any():
        np.testing.assert_array_equal(eig, prior_eig)
        np.testing.assert_array_equal(axes, prior_axes)


@FAST
@given(seeds, st.booleans())
def test_actuator_settings_are_the_impedance_law(seed, with_feedforward):
    rng = np.random.default_rng(seed)
    eig, axes = rng.uniform(30.0, 8000.0, 3), _random_axes(rng)
    inverse_inertia = _random_spd(rng, 0.1, 2.0)
    reference, velocity, acceleration = rng.normal(0, 0.05, (3, 3))
    gear, gain, bias = np.zeros((3, 6)), np.zeros((3, 10)), np.zeros((3, 10))
    ctrl, ctrl_step, damping = np.zeros(3), np.zeros(3), np.zeros(3)
    kernels.write_impedance(
        eig, axes, inverse_inertia, 0.8, reference, velocity,
        acceleration if with_feedforward else np.zeros(0), 0.002,
        gear, gain, bias, ctrl, ctrl_step, damping,
    )  # fmt: skip
    masses = 1.0 / np.einsum("ji,jk,ki->i", axes, inverse_inertia, axes)
    c = 2.0 * 0.8 * np.sqrt(eig * masses)
    np.testing.assert_allclose(damping, c, rtol=1e-12)
    np.testing.assert_array_equal(gear[:, :3], axes.T)
    np.testing.assert_array_equal(gain[:, 0], eig)
    np.testing.assert_array_equal(bias[:, 1], -eig)
    np.testing.assert_array_equal(bias[:, 2], -damping)
    expected = axes.T @ reference + c / eig * (axes.T @ velocity)
    if with_feedforward:
        expected += axes.T @ np.linalg.solve(inverse_inertia, acceleration) / eig
    np.testing.assert_allclose(ctrl, expected, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(ctrl_step, (axes.T @ velocity) * 0.002, rtol=1e-12, atol=1e-16)


@FAST
@given(seeds)
def test_stiffness_and_its_log_are_composed_from_the_eigen_form(seed):
    rng = np.random.default_rng(seed)
    eig, axes = rng.uniform(30.0, 8000.0, 3), _random_axes(rng)
    K = kernels.compose(eig, axes)
    np.testing.assert_allclose(K, (axes * eig) @ axes.T, rtol=1e-12, atol=1e-9)
    np.testing.assert_array_equal(K, K.T)
    upper = np.empty(6)
    kernels.log_upper_triangle(eig, axes, upper)
    log_K = (axes * np.log(eig)) @ axes.T
    np.testing.assert_allclose(upper, log_K[np.triu_indices(3)], rtol=1e-12, atol=1e-12)


@FAST
@given(seeds)
def test_null_space_torque_is_the_projection_and_makes_no_tool_wrench(seed):
    rng = np.random.default_rng(seed)
    jacp, jacr = rng.normal(0, 0.5, (3, 9)), rng.normal(0, 1.0, (3, 9))  # 7 arm joints + 2
    qpos, qvel, posture = rng.normal(0, 1, (3, 9))
    out = np.zeros(7)
    kernels.null_space_torque(jacp, jacr, qpos, qvel, posture, 5.0, 1.0, out)
    J = np.vstack((jacp, jacr))[:, :7]
    tau = 5.0 * (posture[:7] - qpos[:7]) - 1.0 * qvel[:7]
    expected = tau - J.T @ np.linalg.solve(J @ J.T, J @ tau)
    np.testing.assert_allclose(out, expected, rtol=1e-9, atol=1e-12)
    # No tool wrench w makes it: it is orthogonal to every J^T w.
    np.testing.assert_allclose(J @ out, 0.0, atol=1e-10)


def test_largest_ratio_and_the_unrotated_identity():
    assert kernels.largest_ratio(np.array([1.0, -3.0, 2.0, 9.0]), np.array([2.0, 2.0, 4.0])) == 1.5
    np.testing.assert_array_equal(kernels.rotation_matrix(0.0, 0.0, 0.0), np.eye(3))


def test_rotation_vectors_match_scipy_at_every_angle():
    near_pi = np.vstack([np.pi * np.eye(3), (np.pi - 1e-9) * np.eye(3), 3.1 * np.ones((1, 3)) / 3])
    tiny = np.vstack([1e-10 * np.eye(3), np.zeros((1, 3))])
    rotations = Rotation.concatenate(
        [Rotation.random(2000, random_state=1), Rotation.from_rotvec(np.vstack([near_pi, tiny]))]
    )
    vectors = kernels.rotation_vectors(rotations.as_matrix())
    difference = (Rotation.from_rotvec(vectors).inv() * rotations).magnitude()
    assert difference.max() < 1e-12  # the same rotation (at pi the vector's sign is free)
    assert np.linalg.norm(vectors, axis=1).max() <= np.pi + 1e-12


def test_a_mode_refuses_an_action_of_the_wrong_size():
    """The compiled maps do not check bounds: the modes do, naming the mode and the shape."""
    prior = (np.full(3, 100.0), np.eye(3))
    for name, wrong in (("residual", 2), ("residual", 3), ("scratch", 5), ("diagonal", 6)):
        with pytest.raises(ValueError, match=rf"shape \(\d,\) in {name} mode, got \({wrong},\)"):
            make_mode(name).stiffness(np.zeros(wrong), *prior)
    eig, _ = make_mode("residual").stiffness([0.0] * 6, *prior)  # a list is fine
    np.testing.assert_array_equal(eig, prior[0])


def test_largest_ratio_propagates_nan():
    assert np.isnan(kernels.largest_ratio(np.array([np.nan, 1.0]), np.array([1.0, 2.0])))
    assert np.isnan(kernels.largest_ratio(np.array([3.0, np.nan]), np.array([1.0, 2.0])))


@given(st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6), st.floats(0.1, 2.0))
def test_the_compiled_callers_use_todays_rodrigues(action, scale):
    """The compiled callers' axis turn equals ``human_prior.kinematics.rotation_matrix`` run as
    Python: a stale numba cache of the callers (it does not see an edit in another file) fails
    here."""
    from human_prior.kinematics import rotation_matrix

    action = np.array(action)
    axes = Rotation.from_rotvec([0.2, -0.4, 1.1]).as_matrix()
    expected = rotation_matrix(*(scale * action[3:6])) @ axes
    eigenvalues = np.array([3000.0, 900.0, 250.0])
    _, residual = kernels.residual_stiffness(action, eigenvalues, axes, 1.0, scale)
    log_centre = np.log(eigenvalues)
    _, log_range = kernels.log_range_stiffness(action, log_centre, 1.0, 0.0, 20.0, scale, axes)
    np.testing.assert_allclose(residual, expected, atol=1e-14)
    np.testing.assert_allclose(log_range, expected, atol=1e-14)
