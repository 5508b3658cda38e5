"""train/ppo.py end to end: a short run that learns, resume, Ctrl-C, bad inputs; evaluate.py."""

from __future__ import annotations

import json

import pytest
from stable_baselines3 import PPO

from train import evaluate as evaluate_script
from train import ppo

TINY = [
    "--total-timesteps",
    "2048",
    "--eval-freq",
    "1024",
    "--checkpoint-freq",
    "1024",
    "--eval-episodes",
    "4",
    "--n-envs",
    "2",
    "--no-progress-bar",
]


def test_help_explains_every_flag(capsys):
    with pytest.raises(SystemExit):
        ppo.main(["--help"])
    text = capsys.readouterr().out
    for flag in (
        "--mode",
        "--total-timesteps",
        "--seed",
        "--n-envs",
        "--eval-episodes",
        "--out",
        "--resume",
    ):
        assert flag in text
    assert "residual (fine-tune the human prior)" in text


def test_tiny_run_writes_everything_and_resumes(tmp_path):
    out = tmp_path / "run"
    assert ppo.main([*TINY, "--out", str(out)]) == 0
    for name in (
        "config.json",
        "model.zip",
        "model.vecnormalize.pkl",
        "model.json",
        "results.json",
        "results.md",
        "results.csv",
        "evaluations.json",
        "checkpoints/latest.zip",
        "checkpoints/step_1024.zip",
    ):
        assert (out / name).exists(), name
    results = json.loads((out / "results.json").read_text())
    assert [s["policy"] for s in results["summaries"]] == [
        "PPO residual",
        "pure model (K_hat)",
        "expert replay (K_star)",
    ]
    assert results["timesteps"] == 2048 and not results["interrupted"]
    assert list((out / "tb").iterdir())  # TensorBoard logs
    history = json.loads((out / "evaluations.json").read_text())
    assert [h["timesteps"] for h in history] == [1024, 2048]

    assert (
        ppo.main(
            [
                *TINY[:-1],
                "--total-timesteps",
                "4096",
                "--out",
                str(out),
                "--resume",
                str(out / "checkpoints" / "latest.zip"),
                "--no-progress-bar",
            ]
        )
        == 0
    )
    results = json.loads((out / "results.json").read_text())
    assert results["timesteps"] == 4096
    history = json.loads((out / "evaluations.json").read_text())
    assert [h["timesteps"] for h in history][:2] == [1024, 2048] and history[-1][
        "timesteps"
    ] >= 4096

    figures = tmp_path / "eval"
    assert evaluate_script.main([str(out), "--episodes", "3", "--out", str(figures)]) == 0
    for name in ("stiffness_ellipses.png", "force_depth.png", "learning_curve.png"):
        assert (figures / name).stat().st_size > 10_000, name
    assert "| PPO residual (run) |" in (figures / "results.md").read_text()


def test_ctrl_c_saves_checkpoint_and_results(tmp_path, monkeypatch):
    original = PPO.learn

    def interrupted_learn(self, total_timesteps, **kwargs):
        original(self, 1024, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(PPO, "learn", interrupted_learn)
    out = tmp_path / "run"
    assert ppo.main([*TINY, "--out", str(out)]) == 130
    assert (out / "checkpoints" / "interrupted.zip").exists()
    results = json.loads((out / "results.json").read_text())
    assert results["interrupted"] and results["timesteps"] >= 1024


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["--mode", "bogus"], "--mode must be one of"),
        (["--total-timesteps", "-5"], "--total-timesteps must be a positive integer"),
        (["--n-envs", "0"], "--n-envs must be a positive integer"),
        (["--seed", "1000000"], "--seed must lie in"),
        (["--beta", "-1"], "--beta must be positive"),
        (["--resume", "/nonexistent/ckpt.zip"], "checkpoint file not found"),
    ],
)
def test_bad_inputs_fail_in_one_line(argv, fragment, capsys, tmp_path):
    assert ppo.main([*argv, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert fragment in err and len(err.splitlines()) == 1
    assert not (tmp_path / "x").exists()  # nothing written


def test_checkpoint_of_another_mode_or_corrupt_is_refused(tmp_path, capsys):
    out = tmp_path / "run"
    assert ppo.main([*TINY, "--out", str(out)]) == 0
    before = (out / "results.json").read_text()
    assert (
        ppo.main(["--mode", "scratch", "--resume", str(out / "model.zip"), "--out", str(out)]) == 2
    )
    assert "trained in mode 'residual'" in capsys.readouterr().err
    corrupt = tmp_path / "corrupt.zip"
    corrupt.write_bytes(b"not a zip")
    for suffix in (".json", ".vecnormalize.pkl"):
        (tmp_path / f"corrupt{suffix}").write_bytes((out / f"model{suffix}").read_bytes())
    assert ppo.main(["--resume", str(corrupt), "--out", str(out)]) == 2
    assert "corrupt checkpoint" in capsys.readouterr().err
    assert ppo.main(["--out", str(out)]) == 2  # a finished run is not overwritten
    assert (out / "results.json").read_text() == before
    assert evaluate_script.main([str(corrupt), "--out", str(tmp_path / "e")]) == 2


@pytest.mark.slow
def test_short_training_learns_something_measurable(tmp_path):
    """60k steps of residual PPO beat the pure model on the fixed evaluation episodes."""
    out = tmp_path / "learn"
    code = ppo.main(
        [
            "--total-timesteps",
            "60000",
            "--eval-episodes",
            "60",
            "--eval-freq",
            "30000",
            "--out",
            str(out),
            "--no-progress-bar",
        ]
    )
    assert code == 0
    summaries = json.loads((out / "results.json").read_text())["summaries"]
    learned, pure = summaries[0]["success_rate"], summaries[1]["success_rate"]
    assert learned >= pure + 0.10, (learned, pure)
