"""Identification (12), metrics (13)-(14), perturbation estimation, EMG and the cohort."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from human_prior import (
    SUBJECTS,
    compare_stiffness,
    ellipse_area_error,
    emg_activation,
    endpoint_stiffness,
    estimate_stiffness,
    identify,
    log_frobenius,
    model_error,
    mvc_level,
    principal_axis_angle_error,
    spd_exp,
    spd_log,
    stiffness_from_directional,
)
from human_prior.cohort import MAX_ATTEMPTS, MeasurementNoise, measured_stiffness, synthetic_subject
from human_prior.estimation import PROTOCOL_DIRECTIONS, directional_stiffness, protocol_direction


def random_spd(rng, n=None, scale=500.0):
    shape = () if n is None else (n,)
    A = rng.normal(size=shape + (3, 3))
    return scale * (A @ np.swapaxes(A, -1, -2) + 0.5 * np.eye(3))


@pytest.mark.parametrize("subject", ["A", "B", "C", "D"])
def test_noise_free_identification_recovers_parameters(subject):
    data = synthetic_subject(subject, np.random.default_rng(1))
    result = identify(data.l[0], data.r[0], data.p[0], data.K_true[0])
    np.testing.assert_allclose(result.params.as_array(), SUBJECTS[subject].as_array(), rtol=1e-3)
    assert result.model_error < 1e-6


def test_a_trial_that_never_identifies_k_fails_after_bounded_attempts():
    """No perturbation (amplitude 0, exact encoders): no estimate can exist, so the retries end
    with a ValueError naming the subject, the trial and the estimator's reason."""
    silent = MeasurementNoise(amplitude=0.0, displacement_std=0.0)
    with pytest.raises(ValueError, match=rf"subject A, trial \(0, 0\): .*{MAX_ATTEMPTS} attempts"):
        synthetic_subject("A", np.random.default_rng(0), silent)
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="must span three independent directions"):
        measured_stiffness(np.diag([300.0, 200.0, 100.0]), silent, rng)


def test_rejected_trials_are_counted_once_per_repeat():
    """Force noise large enough to reject some estimates: every trial still gets an SPD estimate
    and the rejections are the attempts beyond the first."""
    noisy = MeasurementNoise(force_std=8.0)
    data = synthetic_subject("C", np.random.default_rng(5), noisy)
    assert 0 < data.rejected_trials < MAX_ATTEMPTS * data.p.size
    assert np.linalg.eigvalsh(data.K_measured).min() > 0


def test_noisy_identification_generalises_to_second_repetition():
    data = synthetic_subject("B", np.random.default_rng(2))
    result = identify(data.l[0], data.r[0], data.p[0], data.K_measured[0])
    np.testing.assert_allclose(result.params.as_array(), SUBJECTS["B"].as_array(), rtol=0.05)
    K_eval = endpoint_stiffness(data.l[1], data.r[1], data.p[1], result.params)
    assert model_error(K_eval, data.K_measured[1]) < 0.05
    assert result.n_samples == 42


def test_fixed_alpha_variant_fits_only_c():
    data = synthetic_subject("A", np.random.default_rng(3))
    avg = SUBJECTS["AVG"]
    result = identify(
        data.l[0], data.r[0], data.p[0], data.K_true[0], alpha=(avg.alpha1, avg.alpha2)
    )
    assert (result.params.alpha1, result.params.alpha2) == (avg.alpha1, avg.alpha2)
    free = identify(data.l[0], data.r[0], data.p[0], data.K_true[0])
    assert result.model_error > free.model_error  # the shape is no longer personal


def test_identification_rejects_bad_measurements():
    data = synthetic_subject("A", np.random.default_rng(4))
    bad = data.K_true[0].copy()
    bad[3] = np.diag([100.0, -5.0, 50.0])
    with pytest.raises(ValueError, match="K_measured must be symmetric positive definite"):
        identify(data.l[0], data.r[0], data.p[0], bad)
    asym = data.K_true[0].copy()
    asym[0, 0, 1] += 50.0
    with pytest.raises(ValueError, match="K_measured must be symmetric"):
        identify(data.l[0], data.r[0], data.p[0], asym)
    with pytest.raises(ValueError, match="K_measured must have shape"):
        identify(data.l[0], data.r[0], data.p[0], data.K_true[0][:5])
    with pytest.raises(ValueError, match="bounds"):
        identify(data.l[0], data.r[0], data.p[0], data.K_true[0], bounds=((0, 1),) * 3)


def test_log_frobenius_is_a_distance(rng):
    A, B, C = random_spd(rng, 20), random_spd(rng, 20), random_spd(rng, 20)
    np.testing.assert_allclose(log_frobenius(A, A), 0.0, atol=1e-10)
    np.testing.assert_allclose(log_frobenius(A, B), log_frobenius(B, A))
    assert np.all(log_frobenius(A, C) <= log_frobenius(A, B) + log_frobenius(B, C) + 1e-9)
    # invariant under a common rotation
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    np.testing.assert_allclose(log_frobenius(Q @ A @ Q.T, Q @ B @ Q.T), log_frobenius(A, B))


def test_spd_exp_inverts_spd_log(rng):
    K = random_spd(rng, 10)
    np.testing.assert_allclose(spd_exp(spd_log(K)), K, rtol=1e-9)


def test_model_error_hand_computed():
    K_measured = np.diag([np.e**2, np.e**2, np.e**2])  # log = 2 I, ||.|| = 2 sqrt 3
    K_model = np.diag([np.e**3, np.e**2, np.e**2])  # difference diag(1, 0, 0)
    assert model_error(K_model, K_measured) == pytest.approx(1 / (2 * np.sqrt(3)))


def test_angle_and_area_errors_hand_computed():
    K_measured = np.diag([400.0, 100.0, 100.0])
    theta = 0.3
    c, s = np.cos(theta), np.sin(theta)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    K_model = Rz @ np.diag([200.0, 100.0, 100.0]) @ Rz.T
    assert principal_axis_angle_error(K_model, K_measured, "xy") == pytest.approx(theta)
    assert principal_axis_angle_error(K_model, K_measured, "xz") < theta  # projection shrinks it
    assert ellipse_area_error(K_model, K_measured, "xy") == pytest.approx(0.5)  # 200*100 vs 400*100
    # axes have no sign: a rotation by pi - theta is an error of theta
    R2 = np.array([[-c, -s, 0], [s, -c, 0], [0, 0, 1]])  # rotation by pi - theta
    K_flipped = R2 @ np.diag([200.0, 100.0, 100.0]) @ R2.T
    assert principal_axis_angle_error(K_flipped, K_measured, "xy") == pytest.approx(theta)


def test_compare_stiffness_reports_all_figures(rng):
    K1, K2 = random_spd(rng, 30), random_spd(rng, 30)
    comparison = compare_stiffness(K1, K2).as_dict()
    assert comparison["model_error"] == pytest.approx(model_error(K1, K2))
    assert 0 <= comparison["angle_error_xz"] <= np.pi / 2
    with pytest.raises(ValueError, match="plane"):
        principal_axis_angle_error(K1, K2, "xw")


@given(st.integers(0, 2**31 - 1))
def test_estimate_stiffness_round_trip(seed):
    rng = np.random.default_rng(seed)
    K = random_spd(rng)
    displacements = rng.normal(0.0, 0.01, size=(60, 3))
    forces = -displacements @ K
    np.testing.assert_allclose(estimate_stiffness(displacements, forces), K, rtol=1e-8)


def test_estimate_stiffness_with_noise_is_close(rng):
    K = np.array([[600.0, 80.0, -40.0], [80.0, 300.0, 20.0], [-40.0, 20.0, 200.0]])
    errors = []
    for _ in range(20):
        from human_prior.cohort import perturbation_trial

        d, f = perturbation_trial(K, MeasurementNoise(), rng)
        errors.append(np.abs(estimate_stiffness(d, f) - K).max())
    assert np.mean(errors) < 15.0  # N/m, against eigenvalues of 200-600 N/m
    assert np.mean(errors) > 0.1  # the noise is really there


def test_directional_protocol_off_diagonal_formula(rng):
    K = np.array([[600.0, 80.0, -40.0], [80.0, 300.0, 20.0], [-40.0, 20.0, 200.0]])
    scalar = {}
    for name in PROTOCOL_DIRECTIONS:
        u = protocol_direction(name)
        d = np.linspace(0, 0.01, 30)[:, None] * u
        scalar[name] = directional_stiffness(d, -d @ K, u)
    np.testing.assert_allclose(scalar["xy"], (600 + 300 + 2 * 80) / 2)
    np.testing.assert_allclose(stiffness_from_directional(scalar), K, rtol=1e-12)


def test_estimation_bad_input():
    d = np.eye(3) * 0.01
    with pytest.raises(ValueError, match="displacements must span"):
        estimate_stiffness(np.ones((5, 3)), np.ones((5, 3)))
    with pytest.raises(ValueError, match="forces must be finite"):
        estimate_stiffness(d, np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match="same|shape"):
        estimate_stiffness(d, np.ones((4, 3)))
    with pytest.raises(ValueError, match="positive definite"):
        estimate_stiffness(d, d * 100.0)  # forces push along the displacement: negative stiffness
    with pytest.raises(ValueError, match="missing"):
        stiffness_from_directional({"x": 1.0})


def test_emg_activation_tracks_contraction_level(rng):
    fs = 1000.0
    t = np.arange(0, 4.0, 1 / fs)
    level = np.where(t < 2.0, 0.1, 0.3)
    raw = level * rng.normal(size=t.size)
    mvc = mvc_level(1.0 * rng.normal(size=t.size), fs)
    p = emg_activation(raw, fs, mvc)
    assert p.min() >= 0 and p.max() <= 1
    assert np.median(p[500:1500]) == pytest.approx(0.1, rel=0.2)
    assert np.median(p[2500:3500]) == pytest.approx(0.3, rel=0.2)
    causal = emg_activation(raw, fs, mvc, causal=True)
    assert np.median(causal[2500:3500]) == pytest.approx(0.3, rel=0.2)


def test_emg_bad_input(rng):
    raw = rng.normal(size=500)
    with pytest.raises(ValueError, match="cutoff_hz"):
        emg_activation(raw, 100.0, 1.0, cutoff_hz=60.0)
    with pytest.raises(ValueError, match="sampling_rate"):
        emg_activation(raw, -1.0, 1.0)
    with pytest.raises(ValueError, match="mvc"):
        emg_activation(raw, 1000.0, 0.0)
    with pytest.raises(ValueError, match="raw must be finite"):
        emg_activation(np.full(500, np.nan), 1000.0, 1.0)


def test_cohort_report_script(capsys):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "identify_cohort.py"
    spec = importlib.util.spec_from_file_location("identify_cohort", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["--seed", "3"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| ")]
    assert [row.split("|")[1].strip() for row in rows[1:]] == ["A", "B", "C", "D"]
    assert "13.25%" in rows[1]  # the paper's Table 1 error for subject A, side by side
