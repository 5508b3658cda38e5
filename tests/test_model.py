"""The model against equations (1)-(10), its invariants and hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from human_prior import (
    SUBJECTS,
    ArmModelParams,
    arm_geometry,
    endpoint_stiffness,
    endpoint_stiffness_log,
    principal_axes,
    rotate_stiffness,
    spd_log,
)
from tests.conftest import arm_configurations

AVG = SUBJECTS["AVG"]


@given(arm_configurations())
def test_stiffness_is_symmetric_positive_definite(config):
    l, r, p = config
    K = endpoint_stiffness(l, r, p, AVG)
    np.testing.assert_allclose(K, K.T, atol=1e-9)
    assert np.linalg.eigvalsh(K).min() > 0


@given(arm_configurations())
def test_axes_are_orthonormal_and_right_handed(config):
    l, r, _ = config
    V = principal_axes(l, r)
    np.testing.assert_allclose(V.T @ V, np.eye(3), atol=1e-12)
    assert np.linalg.det(V) == pytest.approx(1.0, abs=1e-12)


@given(arm_configurations())
def test_hand_direction_is_eigenvector_with_eigenvalue_active_component(config):
    l, r, p = config
    K = endpoint_stiffness(l, r, p, AVG)
    u = l / np.linalg.norm(l)
    np.testing.assert_allclose(K @ u, AVG.active_component(p) * u, rtol=1e-9, atol=1e-9)


@given(arm_configurations())
def test_minor_axis_is_normal_to_arm_plane_with_eq_6_eigenvalue(config):
    l, r, p = config
    K = endpoint_stiffness(l, r, p, AVG)
    n = np.cross(r, l)
    n_hat = n / np.linalg.norm(n)
    d2 = np.linalg.norm(n) / np.linalg.norm(l)
    expected = AVG.active_component(p) * AVG.alpha2 * d2
    np.testing.assert_allclose(K @ n_hat, expected * n_hat, rtol=1e-9, atol=1e-9)


@st.composite
def orthogonal_transforms(draw):
    """(M, s): a rotation, and half the time a mirror after it; ``s = det(M)``."""
    axis = np.array(draw(st.tuples(*[st.floats(-1.0, 1.0)] * 3)))
    assume(np.linalg.norm(axis) > 0.1)
    angle = draw(st.floats(-np.pi, np.pi))
    rotation = Rotation.from_rotvec(angle * axis / np.linalg.norm(axis)).as_matrix()
    sign = -1.0 if draw(st.booleans()) else 1.0
    return rotation @ np.diag([1.0, 1.0, sign]), sign


@given(arm_configurations(), orthogonal_transforms())
def test_rotated_or_mirrored_arm_gives_the_rotated_or_mirrored_stiffness(config, transform):
    """Equation (11) for any orthogonal M. A mirror (a left arm from a right one) turns
    n = r x l into -M n: the model's minor axis flips sign against the mirrored frame (so that
    V stays right-handed), and the stiffness must not notice: K(M l, M r) = M K(l, r) M^T."""
    l, r, p = config
    M, sign = transform
    K = endpoint_stiffness(l, r, p, AVG)
    scale = np.abs(K).max()
    np.testing.assert_allclose(
        endpoint_stiffness(M @ l, M @ r, p, AVG), M @ K @ M.T, rtol=1e-9, atol=1e-9 * scale
    )
    log_K = endpoint_stiffness_log(l, r, p, AVG)
    np.testing.assert_allclose(
        endpoint_stiffness_log(M @ l, M @ r, p, AVG), M @ log_K @ M.T, atol=1e-9
    )
    expected_axes = M @ principal_axes(l, r) @ np.diag([1.0, 1.0, sign])
    np.testing.assert_allclose(principal_axes(M @ l, M @ r), expected_axes, atol=1e-9)


@pytest.mark.filterwarnings("ignore:logm result may be inaccurate")
@given(arm_configurations())
def test_closed_form_log_equals_eigh_log_and_logm(config):
    l, r, p = config
    K = endpoint_stiffness(l, r, p, AVG)
    closed = endpoint_stiffness_log(l, r, p, AVG)
    np.testing.assert_allclose(closed, spd_log(K), atol=1e-9)
    np.testing.assert_allclose(closed, scipy.linalg.logm(K).real, atol=1e-7)


def test_hand_computed_configuration():
    # Hand 0.5 m forward, elbow 0.3 m below the midpoint: d1 = 0.5, d2 = 0.3 exactly.
    l = np.array([0.5, 0.0, 0.0])
    r = np.array([0.25, 0.0, -0.3])
    params = ArmModelParams(c1=1000.0, c2=100.0, alpha1=0.25, alpha2=2.0)
    p = 0.2  # A_cc = 300 N/m
    K = endpoint_stiffness(l, r, p, params)
    # lambda1 = 300 along x; lambda2 = 300 * 0.25 / 0.5 = 150 along m; lambda3 = 300 * 2 * 0.3 =
    # 180 along n. n = r x l = (0, -0.15, 0) -> -y; m = n x l -> +z (from the elbow to the l axis).
    np.testing.assert_allclose(K, np.diag([300.0, 180.0, 150.0]), atol=1e-10)
    V = principal_axes(l, r)
    np.testing.assert_allclose(V, [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-12)


def test_second_hand_computed_configuration_off_axis():
    # The same arm rotated 90 degrees about z: K rotates with it (equation 11).
    rotation = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    l = rotation @ np.array([0.5, 0.0, 0.0])
    r = rotation @ np.array([0.25, 0.0, -0.3])
    params = ArmModelParams(c1=1000.0, c2=100.0, alpha1=0.25, alpha2=2.0)
    K = endpoint_stiffness(l, r, 0.2, params)
    np.testing.assert_allclose(K, np.diag([180.0, 300.0, 150.0]), atol=1e-10)
    np.testing.assert_allclose(
        rotate_stiffness(np.diag([300.0, 180.0, 150.0]), rotation), K, atol=1e-10
    )


def test_literal_equation_7_would_be_negative():
    """The pitfall in DESIGN: r . m/|m| is minus the distance; the model uses the distance."""
    l = np.array([0.5, 0.0, 0.0])
    r = np.array([0.25, 0.0, -0.3])
    m = np.cross(np.cross(r, l), l)
    assert r @ m / np.linalg.norm(m) == pytest.approx(-0.3)
    assert arm_geometry(l, r).d2 == pytest.approx(0.3)


def test_batched_matches_single(rng):
    l = rng.normal(size=(4, 5, 3)) * 0.3
    r = rng.normal(size=(4, 5, 3)) * 0.2
    p = rng.uniform(size=(4, 5))
    K = endpoint_stiffness(l, r, p, AVG)
    assert K.shape == (4, 5, 3, 3)
    for index in np.ndindex(4, 5):
        np.testing.assert_allclose(K[index], endpoint_stiffness(l[index], r[index], p[index], AVG))


def test_subjects_table_1():
    assert set(SUBJECTS) == {"A", "B", "C", "D", "AVG"}
    assert SUBJECTS["C"] == ArmModelParams(3942.261, 152.281, 0.252, 1.892)
    mean = np.mean([SUBJECTS[s].as_array() for s in "ABCD"], axis=0)
    np.testing.assert_allclose(mean, SUBJECTS["AVG"].as_array(), rtol=5e-3)  # table rounding


L = np.array([0.4, -0.1, -0.2])
R = np.array([0.1, -0.15, -0.25])


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"l": [np.nan, 0, 0]}, "l must be finite"),
        ({"r": [0.1, np.inf, 0]}, "r must be finite"),
        ({"l": [0.4, 0.1]}, "l must have shape"),
        ({"p": -0.1}, "p must lie in [0, 1]"),
        ({"p": 1.5}, "p must lie in [0, 1]"),
        ({"l": [0.0, 0.0, 0.0]}, "l has zero length"),
        ({"r": [0.0, 0.0, 0.0]}, "r has zero length"),
        ({"r": L * 0.5}, "singular"),
        ({"r": L * 0.5 + [0, 0, 1e-4]}, "singular"),
    ],
)
def test_bad_input_raises_value_error(kwargs, fragment):
    args = {"l": L, "r": R, "p": 0.1, "params": AVG} | kwargs
    with pytest.raises(ValueError, match=fragment.replace("[", r"\[").replace("]", r"\]")):
        endpoint_stiffness(**args)


@pytest.mark.parametrize(
    ("field", "value"),
    [("c1", -1.0), ("c2", 0.0), ("alpha1", -0.2), ("alpha2", 0.0), ("c1", np.nan)],
)
def test_parameters_that_give_non_positive_eigenvalue_are_rejected(field, value):
    values = {"c1": 1.0, "c2": 1.0, "alpha1": 1.0, "alpha2": 1.0} | {field: value}
    with pytest.raises(ValueError, match=field):
        ArmModelParams(**values)


vectors3 = st.lists(st.floats(-4.0, 4.0), min_size=3, max_size=3)


@given(vectors3)
def test_rotation_matrix_is_rodrigues_compiled_or_not(rotation_vector):
    """``human_prior.kinematics.rotation_matrix`` is the one Rodrigues' formula; the control loop
    runs the same function compiled."""
    from envs import kernels
    from human_prior.kinematics import rotation_matrix

    expected = Rotation.from_rotvec(rotation_vector).as_matrix()
    np.testing.assert_allclose(rotation_matrix(*rotation_vector), expected, atol=1e-12)
    np.testing.assert_allclose(kernels.rotation_matrix(*rotation_vector), expected, atol=1e-12)


@given(st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3), vectors3)
def test_sorted_eigh_inverts_compose_spd(log_eigenvalues, rotation_vector):
    from human_prior.model import compose_spd, sorted_eigh

    eigenvalues = np.exp(np.sort(log_eigenvalues)[::-1])
    assume(np.all(np.diff(np.log(eigenvalues)) < -1e-3))  # distinct: the axes are then unique
    axes = Rotation.from_rotvec(rotation_vector).as_matrix()
    K = compose_spd(eigenvalues, axes)
    found, found_axes = sorted_eigh(np.stack([K, 2.0 * K]))
    np.testing.assert_allclose(found[0], eigenvalues, rtol=1e-9)
    np.testing.assert_allclose(found[1], 2.0 * eigenvalues, rtol=1e-9)
    assert np.all(np.linalg.det(found_axes) > 0)  # right-handed
    np.testing.assert_allclose(np.abs(np.sum(found_axes[0] * axes, axis=0)), 1.0, atol=1e-6)
    np.testing.assert_allclose(compose_spd(found[0], found_axes[0]), K, rtol=1e-9, atol=1e-9)
