"""Every bad input of every script is one line on stderr (``error: ...``), exit code 2, and
nothing written: flags, values, missing and corrupt files."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from train import benchmark, ppo, stiffness_map
from train import evaluate_runs as evaluate_script
from train.cli import RunError

GARBAGE = b"\x00not what this file should hold"


def damaged(run: Path, name: str, content: bytes | str = GARBAGE) -> Path:
    """``run`` with the file ``name`` replaced by ``content``."""
    path = run / name
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    return run


def config(tmp: Path, payload: object) -> str:
    path = tmp / "config.json"
    path.write_text(payload if isinstance(payload, str) else json.dumps(payload))
    return str(path)


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def fails_in_one_line(main, argv: list[str], fragment: str, capsys) -> None:
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and len(err.splitlines()) == 1, err
    assert fragment in err, err


def fails_writing_nothing(main, argv, fragment, tmp_path, capsys, watched=None) -> None:
    """``main(--out tmp/x argv)`` fails in one line, creates no tmp/x and leaves ``watched``
    (a run folder) as it was. ``FILE`` in ``argv`` stands for an existing file."""
    file = tmp_path / "file"
    file.write_text("")
    argv = ["--out", str(tmp_path / "x"), *(str(file) if a == "FILE" else a for a in argv)]
    before = None if watched is None else snapshot(watched)
    fails_in_one_line(main, argv, fragment, capsys)
    assert not (tmp_path / "x").exists()
    assert watched is None or snapshot(watched) == before  # nothing written or overwritten


@pytest.fixture
def run(tiny_run, tmp_path):
    """A copy of a finished tiny run, free to damage."""
    return Path(shutil.copytree(tiny_run, tmp_path / "run"))


# Each case: (run, tmp) -> (argv, what the error says). The output folder is tmp/x unless given.
PPO_CASES = {
    "unknown mode": lambda run, tmp: (["--mode", "bogus"], "--mode must be one of"),
    "unknown robot": lambda run, tmp: (
        ["--robot", "ur5"],
        "--robot must be one of floating_peg, arm, got 'ur5'",
    ),
    "unknown tuning robot": lambda run, tmp: (
        ["--tuned-on", "ur5"],
        "--tuned-on must be one of floating_peg, arm, got 'ur5'",
    ),
    "unknown stiffness source": lambda run, tmp: (
        ["--stiffness-source", "other"],
        "--stiffness-source must be one of own, shuffled, mean, constant, flattened, recentred, "
        "recentred-mean, got 'other'",
    ),
    "checkpoint of another robot": lambda run, tmp: (
        ["--robot", "arm", "--n-envs", "2", "--resume", str(run / "model.zip"), "--out", str(run)],
        "was trained with robot 'floating_peg'; resume it with --robot floating_peg, got 'arm'",
    ),
    "checkpoint of another task version": lambda run, tmp: (
        ["--version", "v3", "--n-envs", "2", "--resume", str(run / "model.zip"), "--out", str(run)],
        "resume it with --version v4 and no --env-set",
    ),
    "negative budget": lambda run, tmp: (
        ["--total-timesteps", "-5"],
        "--total-timesteps must be a positive integer, got -5",
    ),
    "no envs": lambda run, tmp: (["--n-envs", "0"], "--n-envs must be a positive integer"),
    "evaluation seed": lambda run, tmp: (["--seed", "1000000"], "--seed must lie in"),
    "negative beta": lambda run, tmp: (
        ["--residual-parameterization", "eigen", "--beta", "-1"],
        "--beta must be a positive number, got -1.0",
    ),
    "eigen option on the log-Euclidean residual": lambda run, tmp: (
        ["--beta", "2"],
        "--beta is the eigen residual's option: it needs --residual-parameterization eigen",
    ),
    "log-Euclidean option on the eigen residual": lambda run, tmp: (
        ["--residual-parameterization", "eigen", "--residual-frame", "task"],
        "--residual-frame is the log_euclidean residual's option",
    ),
    "checkpoint of another residual": lambda run, tmp: (
        ["--residual-frame", "task", "--n-envs", "2", "--resume", str(run / "model.zip")]
        + ["--out", str(run)],
        "was trained with residual_frame 'prior'; resume it with --residual-frame prior",
    ),
    "nan rotation": lambda run, tmp: (
        ["--residual-parameterization", "eigen", "--max-rotation", "nan"],
        "--max-rotation must be a positive number, got nan",
    ),
    "not a number": lambda run, tmp: (["--total-timesteps", "many"], "invalid int value: 'many'"),
    "unknown flag": lambda run, tmp: (["--bogus"], "unrecognized arguments: --bogus"),
    "missing checkpoint": lambda run, tmp: (
        ["--resume", "/nonexistent/ckpt.zip"],
        "checkpoint file not found",
    ),
    "checkpoint with other envs": lambda run, tmp: (
        ["--n-envs", "3", "--resume", str(run / "model.zip"), "--out", str(run)],
        "was trained with 2 envs (a rollout of 2 x 128 steps); resume it with --n-envs 2, got 3",
    ),
    "checkpoint of another mode": lambda run, tmp: (
        ["--mode", "scratch", "--resume", str(run / "model.zip")],
        "trained in mode 'residual'",
    ),
    "corrupt model": lambda run, tmp: (
        ["--resume", str(damaged(run, "model.zip") / "model.zip")],
        "corrupt checkpoint",
    ),
    "corrupt normalizer": lambda run, tmp: (
        ["--resume", str(damaged(run, "model.vecnormalize.pkl") / "model.zip")],
        "corrupt normalizer",
    ),
    "corrupt metadata": lambda run, tmp: (
        ["--resume", str(damaged(run, "model.json") / "model.zip")],
        "corrupt checkpoint metadata",
    ),
    "metadata without shape": lambda run, tmp: (
        ["--resume", str(damaged(run, "model.json", '{"mode": "residual"}') / "model.zip")],
        "env_kwargs must be a dict, got None",
    ),
    "corrupt learning curve": lambda run, tmp: (
        [
            "--resume",
            str(damaged(run, "evaluations.json", "[{") / "checkpoints" / "latest.zip"),
            "--out",
            str(run),
        ],
        "corrupt learning curve",
    ),
    "missing config": lambda run, tmp: (
        ["--config", str(tmp / "none.json")],
        "config not found",
    ),
    "corrupt config": lambda run, tmp: (["--config", config(tmp, "{")], "corrupt config"),
    "config not an object": lambda run, tmp: (
        ["--config", config(tmp, [])],
        "not a JSON object",
    ),
    "bad PPO value in config": lambda run, tmp: (
        ["--config", config(tmp, {"ppo": {"gamma": 2.0}})],
        "ppo.gamma must be a number in (0, 1], got 2.0",
    ),
    "unknown config key": lambda run, tmp: (
        ["--config", config(tmp, {"bogus": 1})],
        "unknown key bogus",
    ),
    "unknown argument in config": lambda run, tmp: (
        ["--config", config(tmp, {"args": {"learning_rate": 0.1}})],
        "unknown key args.learning_rate",
    ),
    "unknown PPO setting in config": lambda run, tmp: (
        ["--config", config(tmp, {"ppo": {"learning_rat": 0.1}})],
        "unknown key ppo.learning_rat",
    ),
    "wrong type in config": lambda run, tmp: (
        ["--config", config(tmp, {"args": {"seed": "zero"}})],
        "args.seed must be of type int, got 'zero'",
    ),
    "bad value in config": lambda run, tmp: (
        ["--config", config(tmp, {"args": {"n_envs": 0}})],
        "--n-envs must be a positive integer",
    ),
    "output is a file": lambda run, tmp: (
        ["--out", str(run / "results.md")],
        "is a file, not a folder",
    ),
    "finished run": lambda run, tmp: (["--out", str(run)], "already holds a finished run"),
    "config does not grant --force": lambda run, tmp: (
        ["--config", config(tmp, {"args": {"force": True}}), "--out", str(run)],
        "already holds a finished run",
    ),
}


@pytest.mark.parametrize("case", PPO_CASES)
def test_ppo_bad_inputs_fail_in_one_line(case, run, tmp_path, capsys):
    argv, fragment = PPO_CASES[case](run, tmp_path)
    fails_writing_nothing(ppo.main, argv, fragment, tmp_path, capsys, watched=run)


EVALUATE_CASES = {
    "no episodes": lambda run, tmp: ([str(run), "--episodes", "0"], "--episodes must be positive"),
    "negative figure seed": lambda run, tmp: (
        [str(run), "--figure-seed", "-1"],
        "--figure-seed must be a non-negative index",
    ),
    "not a number": lambda run, tmp: (["--episodes", "few"], "invalid int value: 'few'"),
    "unknown flag": lambda run, tmp: (["--bogus"], "unrecognized arguments: --bogus"),
    "missing run": lambda run, tmp: ([str(tmp / "none")], "checkpoint file not found"),
    "corrupt metadata": lambda run, tmp: (
        [str(damaged(run, "model.json"))],
        "corrupt checkpoint metadata",
    ),
    "corrupt model": lambda run, tmp: ([str(damaged(run, "model.zip"))], "corrupt checkpoint"),
    "corrupt normalizer": lambda run, tmp: (
        [str(damaged(run, "model.vecnormalize.pkl"))],
        "corrupt normalizer",
    ),
    "corrupt learning curve": lambda run, tmp: (
        [str(damaged(run, "evaluations.json"))],
        "corrupt learning curve",
    ),
    "learning curve of the wrong shape": lambda run, tmp: (
        [str(damaged(run, "evaluations.json", '{"timesteps": 3}'))],
        "not a column per",
    ),
    "output is a file": lambda run, tmp: (
        [str(run), "--out", str(run / "results.md")],
        "is a file, not a folder",
    ),
}


@pytest.mark.parametrize("case", EVALUATE_CASES)
def test_evaluate_bad_inputs_fail_in_one_line(case, run, tmp_path, capsys):
    argv, fragment = EVALUATE_CASES[case](run, tmp_path)
    fails_writing_nothing(evaluate_script.main, argv, fragment, tmp_path, capsys, watched=run)


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["--episodes", "0"], "--episodes must be a positive integer, got 0"),
        (["--workers", "0"], "--workers must be a positive integer, got 0"),
        (["--episodes", "x"], "invalid int value: 'x'"),
        (["--bogus"], "unrecognized arguments: --bogus"),
        (["--out", "FILE"], "is a file, not a folder"),
    ],
)
def test_stiffness_map_bad_inputs_fail_in_one_line(argv, fragment, tmp_path, capsys):
    fails_writing_nothing(stiffness_map.main, argv, fragment, tmp_path, capsys)


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["--seeds", "0"], "--seeds must be a positive integer, got 0"),
        (["--budget", "-1"], "--budget must be a positive integer, got -1"),
        (["--budget", "1000", "--eval-interval", "5000"], "must not exceed --budget (1000)"),
        (["--learners", "bogus"], "invalid choice: 'bogus'"),
        (["--learners", "residual", "residual"], "--learners must not repeat a learner"),
        (["--reps", "x"], "invalid int value: 'x'"),
        (["--bogus"], "unrecognized arguments: --bogus"),
        (["--out", "FILE"], "is a file, not a folder"),
        (["--no-tuned", "--tuned-on", "floating_peg"], "it contradicts --no-tuned"),
        (["--tuned", "--tuned-on", "moon"], "invalid choice: 'moon'"),
    ],
)
def test_benchmark_bad_inputs_fail_in_one_line(argv, fragment, tmp_path, capsys):
    fails_writing_nothing(benchmark.main, argv, fragment, tmp_path, capsys)


def test_benchmark_refuses_a_corrupt_curve_instead_of_wiping_it(tmp_path, capsys):
    curve = tmp_path / "runs" / "residual-tuned-s0" / "curve.json"  # --tuned by default
    curve.parent.mkdir(parents=True)
    curve.write_bytes(GARBAGE)
    argv = ["--learners", "residual", "--seeds", "1", "--budget", "512", "--eval-interval", "512"]
    fails_in_one_line(benchmark.main, [*argv, "--out", str(tmp_path)], "corrupt curve", capsys)
    assert curve.read_bytes() == GARBAGE


def test_stiffness_map_stores_the_best_constant_the_study_reads(tmp_path):
    """``best_constant.json`` is the map's best #1, rounded as published, and the study's reader
    takes it from a folder of such files (``train/best_constants/``)."""
    from train.stored import read_best_constants

    out = tmp_path / "map"
    argv = ["--episodes", "2", "--workers", "1", "--search-candidates", "6"]
    argv += ["--search-episodes", "2", "--fresh-episodes", "2", "--out", str(out)]
    assert stiffness_map.main(argv) == 0
    record = json.loads((out / "best_constant.json").read_text())
    stored = json.loads((out / "stiffness_map.json").read_text())
    best = np.array(stored["stiffness"]["best constant #1 (CMA-ES)"])
    np.testing.assert_array_equal(record["stiffness"], np.round(best, 1))
    assert record["robot"] == "floating_peg" and record["command"].endswith(" ".join(argv))
    assert record["fresh_episodes"] == 2 and 0.0 <= record["fresh_success_rate"] <= 1.0
    folder = tmp_path / "best_constants"
    folder.mkdir()
    (folder / "floating_peg.json").write_text(json.dumps(record))
    assert record["version"] == "v4"  # the map's default task
    assert read_best_constants(folder, "v4") == {
        "floating_peg": tuple(map(tuple, record["stiffness"]))
    }
    with pytest.raises(RunError, match="version 'v4' is not 'v3'"):  # never another version's
        read_best_constants(folder, "v3")
    (folder / "arm.json").write_text(json.dumps(record))  # a file that names another robot
    with pytest.raises(RunError, match="robot 'floating_peg' is not the file's 'arm'"):
        read_best_constants(folder, "v4")


def test_the_stored_best_constants_are_spd():
    from train.stored import BEST_CONSTANTS_BY_VERSION

    for version, constants in BEST_CONSTANTS_BY_VERSION.items():
        assert sorted(constants) == ["arm", "floating_peg"], version
        for K in constants.values():
            assert np.allclose(K, np.transpose(K)) and np.all(np.linalg.eigvalsh(K) > 0)
