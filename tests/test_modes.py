"""The residual's two parameterisations: the prior at ``a = 0`` exactly, an exact inverse within
the bounds, smoothness, and bounds that hold the correction ``K_star`` needs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from envs.modes import LogEuclideanResidualMode, ResidualMode, make_mode
from human_prior.model import compose_spd
from scripts import residual_reach

actions = st.lists(st.floats(-0.98, 0.98), min_size=6, max_size=6).map(np.array)
seeds = st.integers(0, 2**32 - 1)


def random_prior(seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    axes, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    axes[:, 2] *= np.sign(np.linalg.det(axes))
    return np.sort(np.exp(rng.uniform(4.0, 8.5, 3)))[::-1], axes


RESIDUALS = {
    "eigen": make_mode("residual"),
    "log_euclidean, prior frame": make_mode("residual", residual_parameterization="log_euclidean"),
    "log_euclidean, task frame": make_mode(
        "residual", residual_parameterization="log_euclidean", residual_frame="task"
    ),
}


@pytest.mark.parametrize("name", RESIDUALS)
@settings(max_examples=60, deadline=None)
@given(seed=seeds)
def test_zero_action_is_the_prior_exactly(name, seed):
    """Exactly at zero, and continuously so: a tiny action commands nearly the prior (the
    log-Euclidean form's shortcut at ``a = 0`` hides no jump)."""
    eigenvalues, axes = random_prior(seed)
    prior = compose_spd(eigenvalues, axes)
    got_eigenvalues, got_axes = RESIDUALS[name].stiffness(np.zeros(6), eigenvalues, axes)
    np.testing.assert_array_equal(compose_spd(got_eigenvalues, got_axes), prior)
    tiny = compose_spd(*RESIDUALS[name].stiffness(np.full(6, 1e-9), eigenvalues, axes))
    np.testing.assert_allclose(tiny, prior, rtol=0, atol=1e-7 * np.abs(prior).max())


@pytest.mark.parametrize("name", RESIDUALS)
@settings(max_examples=80, deadline=None)
@given(action=actions, seed=seeds)
def test_the_inverse_is_exact_within_the_bounds(name, action, seed):
    """``action_for`` of the stiffness an action commands commands it again (the eigen form's
    action itself may differ: the same K has 24 writings)."""
    mode = RESIDUALS[name]
    eigenvalues, axes = random_prior(seed)
    K = compose_spd(*mode.stiffness(action, eigenvalues, axes))
    again = compose_spd(*mode.stiffness(mode.action_for(K, eigenvalues, axes), eigenvalues, axes))
    np.testing.assert_allclose(again, K, rtol=1e-9, atol=1e-9 * np.abs(K).max())
    if isinstance(mode, LogEuclideanResidualMode):
        np.testing.assert_allclose(mode.action_for(K, eigenvalues, axes), action, atol=1e-9)


def test_log_euclidean_is_smooth_near_an_isotropic_prior():
    """Near an isotropic prior the eigen form's axes are arbitrary, the task-frame correction's
    are not: a small change of the prior (which swaps its axes) or of the action changes ``K``
    little, and the change is linear in the action's size."""
    mode = RESIDUALS["log_euclidean, task frame"]
    rng = np.random.default_rng(0)
    action = rng.uniform(-1, 1, 6)
    base = np.array([1000.0, 1000.5, 999.5])
    K = {}
    for label, axes in (("one", np.eye(3)), ("turned", np.linalg.qr(rng.normal(size=(3, 3)))[0])):
        axes = axes * np.sign(np.linalg.det(axes))
        K[label] = compose_spd(*mode.stiffness(action, np.sort(base)[::-1], axes))
    assert np.abs(K["one"] - K["turned"]).max() < 1e-3 * np.abs(K["one"]).max()
    eigenvalues, axes = np.sort(base)[::-1], np.eye(3)
    prior = compose_spd(eigenvalues, axes)
    steps = [
        np.abs(compose_spd(*mode.stiffness(h * action, eigenvalues, axes)) - prior).max()
        for h in (1e-3, 2e-3)
    ]
    assert steps[1] == pytest.approx(2 * steps[0], rel=1e-2)


def test_bad_residual_options_are_refused_by_name():
    with pytest.raises(ValueError, match="residual_parameterization"):
        make_mode("residual", residual_parameterization="cholesky")
    with pytest.raises(ValueError, match="frame"):
        make_mode("residual", residual_parameterization="log_euclidean", residual_frame="tool")
    with pytest.raises(ValueError, match="diagonal_bound"):
        LogEuclideanResidualMode(diagonal_bound=0.0)
    with pytest.raises(ValueError, match="residual_bounds"):
        make_mode("residual", residual_parameterization="log_euclidean", residual_bounds=(1.0,))
    with pytest.raises(ValueError, match="residual_frame"):
        make_mode("scratch", residual_frame="tool")
    with pytest.raises(ValueError, match="residual_rotation"):
        make_mode("residual", residual_parameterization="log_euclidean", residual_rotation=False)


def test_exploration_scales_are_what_an_action_unit_is_worth():
    assert (
        RESIDUALS["log_euclidean, prior frame"].exploration_scale().tolist()
        == [1.7] * 3 + [1.2] * 3
    )
    assert (
        ResidualMode(beta=2.0, max_rotation=1.2).exploration_scale().tolist()
        == [2.0] * 3 + [1.2] * 3
    )


def test_the_default_bounds_hold_the_measured_correction():
    """The bounds (1.7 on the diagonal, 1.2 off it) were read from the correction
    ``F^T (log K_star - log K_hat) F`` over every control step of the first 200 calibration
    episodes (``scripts/residual_reach.py --bounds``: 99th percentiles 1.72 and 1.11); on 100
    calibration episodes that choice did not see, at least 98.5% of the components lie within."""
    diagonal, off_diagonal = residual_reach.corrections(100, "prior", first=200)
    assert np.mean(np.abs(diagonal) <= 1.7) >= 0.985
    assert np.mean(np.abs(off_diagonal) <= 1.2) >= 0.985


@pytest.mark.parametrize("frame", ["prior", "task"])
def test_the_env_takes_the_log_euclidean_residual(frame):
    """Gymnasium's and SB3's checkers pass, and a zero action commands the prior in the env."""
    from gymnasium.utils.env_checker import check_env as gym_check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    from envs import PegInHoleEnv

    kwargs = {"residual_parameterization": "log_euclidean", "residual_frame": frame}
    gym_check_env(PegInHoleEnv(**kwargs), skip_render_check=True)
    sb3_check_env(PegInHoleEnv(**kwargs))
    env = PegInHoleEnv(**kwargs)
    env.reset(seed=3)
    prior = env.prior_stiffness
    *_, info = env.step(np.zeros(6, dtype=np.float32))
    np.testing.assert_allclose(info["stiffness"], prior, rtol=1e-12)


@pytest.mark.parametrize(
    "name, options",
    [
        ("residual", {}),
        ("residual", {"residual_frame": "task"}),
        ("residual", {"residual_parameterization": "eigen"}),
        ("scratch", {}),
        ("prior", {}),
    ],
)
def test_the_prior_action_commands_the_prior(name, options):
    """``prior_action`` (the pure model's baseline, asked of the mode, not of the env): zero for
    the residuals, the inverse elsewhere; either way it commands ``K_hat``."""
    mode = make_mode(name, **options)
    eigenvalues = np.array([3000.0, 900.0, 250.0])
    axes = Rotation.from_rotvec([0.3, -0.5, 0.9]).as_matrix()
    action = mode.prior_action(eigenvalues, axes)
    if mode.residual:
        np.testing.assert_array_equal(action, np.zeros(mode.action_size))
    commanded = compose_spd(*mode.stiffness(action, eigenvalues, axes))
    np.testing.assert_allclose(commanded, compose_spd(eigenvalues, axes), rtol=1e-9, atol=1e-6)


def test_source_gaps_are_one_gap_in_two_frames():
    """``scripts/residual_reach.py --sources``: the prior's axes only rotate the gap (its norm is
    the task frame's), and the own prior's gap is ``log K_star - log K_hat`` itself."""
    gaps = residual_reach.source_gaps(3, "own")
    task, axes = gaps["task frame"], gaps["prior's axes"]
    assert task.shape == axes.shape and task.shape[0] == 3 and task.shape[2:] == (3, 3)
    norms = [np.linalg.norm(x, axis=(-2, -1)) for x in (task, axes)]
    np.testing.assert_allclose(norms[0], norms[1], rtol=1e-9)
    mean = residual_reach.source_gaps(3, "mean")["task frame"]
    assert not np.allclose(mean, task)  # another prior, the same K_star


def test_the_eigen_residual_inverts_on_the_population_mean_prior():
    """The mean prior's axes are right-handed (``sorted_eigh``; before, left-handed, and the eigen
    residual's inverse, which reads them as a rotation, missed ``K`` by 29% at the median): an
    action's stiffness maps back to the action."""
    from envs.tasks.peg_in_hole import PegInHoleEnv

    env = PegInHoleEnv(mode="residual", residual_parameterization="eigen", stiffness_source="mean")
    env.reset(seed=5)
    schedule = env.prior_schedule
    assert np.all(np.linalg.det(schedule.axes) > 0)
    action = np.array([0.3, -0.2, 0.1, 0.2, -0.1, 0.15])
    K = compose_spd(*env.action_to_stiffness(action, 0))
    np.testing.assert_allclose(env.stiffness_to_action(K), action, atol=1e-5)


@pytest.mark.parametrize("name", ["bogus", ["residual"], None])
def test_an_unknown_mode_is_a_value_error_naming_the_choices(name):
    with pytest.raises(ValueError, match="mode must be one of .*'residual'"):
        make_mode(name)
