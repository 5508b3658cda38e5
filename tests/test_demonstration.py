"""Demonstrations: the recorded data, the loader (NPZ/CSV schema, bad files), the model along it."""

from __future__ import annotations

import numpy as np
import pytest

from human_prior import SUBJECTS, endpoint_stiffness
from human_prior.demonstration import Demonstration, load_demonstration
from human_prior.kinematics import elbow_position
from human_prior.strategy import TaskConditions, demonstrate, sample_operator


def generate_demonstration(rng):
    conditions = TaskConditions(0.005, np.array([2.0, -3.0, 0.0]), 0.6)
    return demonstrate(conditions, sample_operator(rng)).demonstration


def test_generated_demonstration_is_realistic(rng):
    demo = generate_demonstration(rng)
    upper = np.linalg.norm(demo.elbow - demo.shoulder, axis=1)
    forearm = np.linalg.norm(demo.hand - demo.elbow, axis=1)
    np.testing.assert_allclose(upper, upper[0], atol=1e-9)  # rigid segments
    np.testing.assert_allclose(forearm, forearm[0], atol=1e-9)
    assert 0.25 < upper[0] < 0.36 and 0.29 < forearm[0] < 0.4
    tip = demo.peg_tip
    assert tip[0, 2] > 0.02 and tip[-1, 2] < -0.02  # from above the hole to inside it
    # co-contraction is raised against the cable, then dropped once the part holds the peg
    assert demo.activation[0] > demo.activation[-1]
    # elbow below the shoulder-hand line's midpoint: a natural posture
    assert np.all(demo.elbow[:, 2] < 0.5 * (demo.shoulder[:, 2] + demo.hand[:, 2]))


def test_prior_is_model_in_task_frame(rng):
    demo = generate_demonstration(rng)
    K_task = demo.prior_stiffness(SUBJECTS["A"])
    K_shoulder = endpoint_stiffness(demo.l, demo.r, demo.activation, SUBJECTS["A"])
    np.testing.assert_allclose(demo.to_shoulder_frame(K_task), K_shoulder, rtol=1e-10, atol=1e-8)


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_save_load_round_trip(tmp_path, rng, suffix):
    demo = generate_demonstration(rng)
    path = tmp_path / f"demo{suffix}"
    (demo.save_npz if suffix == ".npz" else demo.save_csv)(path)
    loaded = load_demonstration(path)
    for name in ("time", "shoulder", "elbow", "hand", "activation", "shoulder_rotation"):
        np.testing.assert_allclose(getattr(loaded, name), getattr(demo, name), rtol=1e-12)


def _write_npz(path, demo, **changes):
    arrays = {k: getattr(demo, k) for k in ("time", "shoulder", "elbow", "hand", "activation")}
    arrays.update(changes)
    arrays = {k: v for k, v in arrays.items() if v is not None}
    np.savez(path, **arrays)


@pytest.mark.parametrize(
    ("change", "fragment"),
    [
        ({"hand": None}, "missing key"),
        ({"elbow": np.zeros((5, 3))}, "elbow must have shape"),
        ({"activation": np.full(251, np.nan)}, "activation must be finite"),
        ({"time": np.r_[0.0, 0.1, 0.05, np.arange(3, 251) * 0.01]}, "strictly increasing"),
        ({"activation": np.full(251, 1.5)}, r"activation must lie in \[0, 1\]"),
    ],
)
def test_loader_rejects_bad_files(tmp_path, rng, change, fragment):
    demo = generate_demonstration(rng)
    path = tmp_path / "bad.npz"
    _write_npz(path, demo, **change)
    with pytest.raises(ValueError, match=fragment):
        load_demonstration(path)


def test_loader_refuses_pickles_and_unknown_files(tmp_path, rng):
    path = tmp_path / "pickled.npz"
    demo = generate_demonstration(rng)
    _write_npz(path, demo, hand=np.array([{"a": 1}] * 251, dtype=object))
    with pytest.raises(ValueError):
        load_demonstration(path)
    with pytest.raises(ValueError, match="no demonstration file"):
        load_demonstration(tmp_path / "absent.npz")
    (tmp_path / "x.txt").write_text("1")
    with pytest.raises(ValueError, match=".npz or .csv"):
        load_demonstration(tmp_path / "x.txt")
    csv = tmp_path / "short.csv"
    csv.write_text("time,activation\n0,0.1\n0.1,0.1\n")
    with pytest.raises(ValueError, match="missing column"):
        load_demonstration(csv)


def test_demonstration_validates_directly():
    t = np.linspace(0, 1, 5)
    points = np.zeros((5, 3))
    with pytest.raises(ValueError, match="shoulder_rotation"):
        Demonstration(t, points, points, points, np.zeros(5), shoulder_rotation=np.ones((3, 3)))


def test_trusted_construction_equals_the_checked_one(rng):
    demo = generate_demonstration(rng)
    fields = {
        k: getattr(demo, k)
        for k in (
            *("time", "shoulder", "elbow", "hand", "activation"),
            "shoulder_rotation",
            "grip_offset",
        )
    }
    checked = Demonstration(**fields)
    for name, value in fields.items():
        np.testing.assert_array_equal(getattr(checked, name), value)
    with pytest.raises(ValueError, match="strictly increasing"):
        Demonstration(**(fields | {"time": fields["time"][::-1]}))


def test_elbow_position_takes_one_arm_per_row_and_names_bad_lengths():
    rng = np.random.default_rng(4)
    hands = rng.uniform([0.25, -0.2, -0.4], [0.4, 0.2, -0.2], (5, 7, 3))
    upper, fore = rng.uniform(0.27, 0.33, (5, 1)), rng.uniform(0.31, 0.37, (5, 1))
    swivel = rng.uniform(-0.8, -0.2, (5, 7))
    rows = elbow_position(hands, upper, fore, swivel)
    for i in range(5):
        alone = elbow_position(hands[i], float(upper[i, 0]), float(fore[i, 0]), swivel[i])
        np.testing.assert_allclose(rows[i], alone, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(np.linalg.norm(rows[i], axis=-1), upper[i, 0], rtol=1e-12)
    with pytest.raises(ValueError, match="upper_arm must be positive"):
        elbow_position(hands, np.r_[0.3, 0.3, -0.3, 0.3, 0.3][:, None], fore, swivel)
    with pytest.raises(ValueError, match="out of reach"):
        elbow_position(hands, upper, np.full((5, 1), 0.05), swivel)
