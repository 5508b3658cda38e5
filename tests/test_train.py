"""train/ppo.py end to end: a short run that writes everything, resuming on schedule, Ctrl-C and
a real SIGTERM, repeating a run from its config.json; evaluate_runs.py's figures. The one-line
errors of every script are in test_cli.py."""

from __future__ import annotations

import importlib.metadata
import json
import os
import shutil
import signal
import time
from dataclasses import asdict, fields
from pathlib import Path

import numpy as np
import pytest
from stable_baselines3 import PPO

from agents.evaluation import evaluate, evaluation_seeds
from agents.policies import PureModelPolicy
from agents.ppo import ppo_settings
from envs import PegInHoleEnv
from envs.config import to_dict
from envs.tasks.peg_in_hole.config import version_overrides
from tests.conftest import TINY_RUN, start_script
from train import evaluate_runs as evaluate_script
from train import ppo
from train.callbacks import CURVE_COLUMNS, LearningCurve, next_multiple
from train.cli import RunError
from train.provenance import PACKAGES
from train.tuned_choices import tuned_on, tuned_settings

TUNED = tuned_on("floating_peg")  # the stored tuning the default runs take
EVERY = 1024  # TINY_RUN's --eval-freq and --checkpoint-freq


def schedule(last: int) -> list[int]:
    """The evaluation and checkpoint steps of a tiny run that ended at ``last``."""
    return list(range(EVERY, last + 1, EVERY))


def group_ends(group: int, within: float) -> bool:
    """Whether every process of ``group`` is gone within ``within`` seconds (multiprocessing's
    helpers end when their pipes close, a moment after the parent)."""
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        try:
            os.killpg(group, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.2)
    return False


def evaluated_steps(out: Path) -> list[int]:
    return json.loads((out / "evaluations.json").read_text())["timesteps"]


def checkpointed_steps(out: Path) -> list[int]:
    names = (path.stem for path in (out / "checkpoints").glob("step_*.zip"))
    return sorted(int(name.removeprefix("step_")) for name in names)


def copy_run(run: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(run, tmp_path / "run"))


def resume(out: Path, checkpoint: str, total: int) -> int:
    return ppo.main(
        [
            *TINY_RUN,
            "--total-timesteps",
            str(total),
            "--out",
            str(out),
            "--resume",
            str(out / "checkpoints" / checkpoint),
        ]
    )


def test_help_explains_every_flag(capsys):
    with pytest.raises(SystemExit):
        ppo.main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    for flag in (
        "--mode",
        "--total-timesteps",
        "--seed",
        "--n-envs",
        "--eval-episodes",
        "--out",
        "--resume",
        "--config",
    ):
        assert flag in text
    assert "residual (fine-tune the human prior)" in text
    for item in fields(ppo.Args):  # every field is a flag with its help text
        assert "--" + item.name.replace("_", "-") in text
        assert " ".join(item.metadata["help"].split()) in text


def test_flags_come_from_the_args_fields():
    args, settings = ppo.parse_args([])
    assert args == ppo.Args() and settings == ppo_settings(
        **dict(tuned_settings("residual", "floating_peg"))
    )
    assert ppo.parse_args(["--no-tuned"])[1] == ppo_settings()  # the equal defaults
    assert ppo.parse_args(["--mode", "diagonal"])[1] == ppo_settings(**TUNED.get("diagonal", {}))
    eigen = ppo.parse_args(["--residual-parameterization", "eigen"])[1]
    assert eigen == ppo_settings(**dict(tuned_settings("residual-eigen", "floating_peg")))
    args, _ = ppo.parse_args(["--no-residual-rotation", "--beta", "0.5", "--n-envs", "3"])
    assert args == ppo.Args(residual_rotation=False, beta=0.5, n_envs=3)


def test_a_config_of_a_run_before_the_versions_repeats_v3(tmp_path):
    """A run's own config.json from before ``--version`` (its env_id, or none, names the task it
    ran) repeats that task, not today's default; a hand-written config without it takes the
    default."""
    path = tmp_path / "config.json"
    for env_id, version in (("PegInHoleArm-v3", "v3"), (None, "v3"), ("PegInHole-v4", "v4")):
        record = {"args": {"seed": 3}, "git_commit": "0" * 40}
        record |= {} if env_id is None else {"env_id": env_id}
        path.write_text(json.dumps(record))
        assert ppo.parse_args(["--config", str(path)])[0].version == version, env_id
    path.write_text(json.dumps({"args": {"seed": 3}}))
    assert ppo.parse_args(["--config", str(path)])[0].version == ppo.Args().version


def test_env_set_gives_the_env_dotted_overrides_and_a_config_repeats_them(tmp_path):
    from envs.tasks.peg_in_hole.config import DEFAULT_VERSION
    from train.run_config import env_kwargs_of

    argv = ["--env-set", "mode.residual_bounds=[2.0,1.5]", "reward.force_weight=0.25"]
    args, _ = ppo.parse_args(argv)
    assert args.env_set == ("mode.residual_bounds=[2.0,1.5]", "reward.force_weight=0.25")
    kwargs = env_kwargs_of(args)
    assert kwargs["overrides"] == version_overrides(DEFAULT_VERSION) | {
        "mode.residual_bounds": [2.0, 1.5],
        "reward.force_weight": 0.25,
    }
    tree = PegInHoleEnv.resolve_config(**kwargs)
    assert tree.mode.residual_bounds == (2.0, 1.5) and tree.reward.force_weight == 0.25
    path = tmp_path / "config.json"
    path.write_text(json.dumps({"args": {"env_set": list(args.env_set)}}))
    assert ppo.parse_args(["--config", str(path)])[0].env_set == args.env_set
    path.write_text(json.dumps({"args": {"env_set": "mode.beta=2"}}))
    with pytest.raises(RunError, match="args.env_set must be of type tuple"):
        ppo.parse_args(["--config", str(path)])
    for bad, message in (
        ("mode.bta=2", "'bta' is not one of"),
        ("mode.beta", "PATH=VALUE"),
        ("robot=arm", "set it with --robot"),  # a flag's path: the flag, or the two disagree
        ("mode.beta=2", "set it with --beta"),
        ("mode.stiffness_range=[50]", "ModeConfig.stiffness_range must be two positive numbers"),
        ("controller.control_dt=fast", "ControllerConfig.control_dt must be a positive number"),
    ):
        with pytest.raises(RunError, match=message):
            ppo.validate(ppo.parse_args(["--env-set", bad])[0])
    with pytest.raises(RunError, match="--stiffness-source constant needs its stiffness"):
        ppo.validate(ppo.parse_args(["--stiffness-source", "constant"])[0])
    constant = "prior.constant_stiffness=[[900,0,0],[0,700,0],[0,0,2500]]"
    on_a_constant = ppo.parse_args(["--stiffness-source", "constant", "--env-set", constant])[0]
    ppo.validate(on_a_constant)
    on_a_constant_tree = PegInHoleEnv.resolve_config(**env_kwargs_of(on_a_constant))
    assert on_a_constant_tree.prior.constant_stiffness[2][2] == 2500
    twice = ppo.parse_args(
        ["--env-set", "reward.force_weight=1", "--env-set", "task.force_limit=35"]
    )
    assert twice[0].env_set == ("reward.force_weight=1", "task.force_limit=35")  # repeats add up
    from train.run import env_choice

    assert env_choice(kwargs)["overrides"] == kwargs["overrides"]  # the reference rows' too


def test_a_run_takes_the_tuned_setting_of_the_learner_with_its_action_space():
    from train.learners import LEARNERS
    from train.tuned_choices import action_space_of, tuned_learner_of

    for name in TUNED:  # every tuned learner is its own
        assert tuned_learner_of(LEARNERS[name].env_kwargs()) == name
    for control in ("residual", "residual-shuffled", "residual-mean", "residual-observes-none"):
        assert tuned_learner_of(LEARNERS[control].env_kwargs()) == "residual-prior-axes"
    assert tuned_learner_of(LEARNERS["residual-beta2"].env_kwargs()) == "residual-eigen"
    # a residual on a constant base is another action space: its a = 0 is the constant
    on_the_constant = LEARNERS["residual-best-constant"].env_kwargs()
    assert tuned_learner_of(on_the_constant) == "residual-best-constant"
    observing = LEARNERS["residual-best-constant-observes-own"].env_kwargs()
    assert tuned_learner_of(observing) == "residual-best-constant"  # what it sees is not its a
    spaces = {
        action_space_of(LEARNERS[name].env_kwargs())
        for name in (
            "residual",
            "residual-best-constant",
            "residual-flattened",
            "residual-recentred",
        )
    }
    assert len(spaces) == 4  # four bases, four action spaces
    another = on_the_constant | {"constant_stiffness": np.diag([900.0, 700.0, 2500.0])}
    assert tuned_learner_of(another) is None  # another constant: another a = 0, no tuning
    assert tuned_learner_of({"mode": "scratch", "stiffness_source": "mean"}) == "scratch"
    on_the_arm = {"mode": "residual", "robot": "arm"}
    assert tuned_learner_of(on_the_arm) is None  # the arm has no tuning of its own
    assert tuned_learner_of(on_the_arm, "floating_peg") == "residual-prior-axes"
    shuffled = ppo.parse_args(["--stiffness-source", "shuffled"])[1]
    assert shuffled == ppo_settings(**dict(tuned_settings("residual", "floating_peg")))
    other_task = ppo.parse_args(["--env-set", "task.stiffness_gain=2.2"])[1]
    assert other_task == shuffled  # the task's values do not change the action space
    beta = ppo.parse_args(["--residual-parameterization", "eigen", "--beta", "1.5"])[1]
    assert beta == ppo_settings(**dict(tuned_settings("residual-eigen", "floating_peg")))
    other_start = {"mode": "scratch", "origin_stiffness": [[900.0, 0, 0], [0, 900, 0], [0, 0, 900]]}
    assert tuned_learner_of(other_start) is None  # scratch from another a = 0: not tuned
    origin = ppo.settings_origin(ppo.parse_args([])[0])
    assert origin == (
        "tuned for residual-prior-axes on floating_peg (train/tuned/floating_peg.json; "
        "tuned on v3, this run is v4)"
    )
    v3 = ppo.settings_origin(ppo.parse_args(["--version", "v3"])[0])
    assert v3 == "tuned for residual-prior-axes on floating_peg (train/tuned/floating_peg.json)"
    arm, settings = ppo.parse_args(["--robot", "arm"])
    assert settings == ppo_settings() and "arm has no stored tuning" in ppo.settings_origin(arm)
    arm, settings = ppo.parse_args(["--robot", "arm", "--tuned-on", "floating_peg"])
    assert settings == ppo_settings(**dict(tuned_settings("residual", "floating_peg")))
    assert ppo.settings_origin(arm).startswith("tuned for residual-prior-axes on floating_peg")
    assert "no learner tuned on floating_peg has this action" in ppo.settings_origin(
        ppo.Args(mode="scratch", env_set=("mode.origin_stiffness=[[900,0,0],[0,900,0],[0,0,900]]",))
    )


def test_a_run_on_the_arm_with_another_episodes_prior_compares_like_with_like(tmp_path):
    """``--robot`` and ``--stiffness-source`` reach the training envs, the config and the
    reference rows: the pure model and the expert of the table are those of the same robot and
    schedules, on the same episodes; the default folder name says which."""
    out = tmp_path / "arm"
    argv = [*TINY_RUN, "--robot", "arm", "--stiffness-source", "shuffled", "--out", str(out)]
    assert ppo.main(argv) == 0
    config = json.loads((out / "config.json").read_text())
    v4 = json.loads(json.dumps(version_overrides("v4")))  # the default task version's
    assert config["env_kwargs"] == {
        "mode": "residual",
        "robot": "arm",
        "stiffness_source": "shuffled",
        "residual_parameterization": "log_euclidean",
        "residual_frame": "prior",
        "overrides": v4,
    }
    results = json.loads((out / "results.json").read_text())
    seeds = evaluation_seeds(len(np.load(out / "eval_seeds.npy")))
    pure, _ = evaluate(
        PureModelPolicy,
        {"mode": "residual", "robot": "arm", "stiffness_source": "shuffled", "overrides": v4},
        seeds,
        "pure model (K_hat)",
    )
    assert results["summaries"][1] == asdict(pure)
    args = ppo.Args(mode="scratch", robot="arm", stiffness_source="mean", seed=3)
    assert ppo.default_out(args) == "runs/ppo-scratch-arm-mean-s3"
    assert ppo.default_out(ppo.Args()) == "runs/ppo-residual-s0"


def test_tiny_run_writes_everything(tiny_run):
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
    ):
        assert (tiny_run / name).exists(), name
    results = json.loads((tiny_run / "results.json").read_text())
    assert [s["policy"] for s in results["summaries"]] == [
        "PPO residual",
        "pure model (K_hat)",
        "expert replay (K_star)",
    ]
    assert results["timesteps"] == 2048 and not results["interrupted"]
    assert results["stopped_by"] is None
    assert list((tiny_run / "tb").iterdir())  # TensorBoard logs
    assert evaluated_steps(tiny_run) == checkpointed_steps(tiny_run) == [1024, 2048]


def test_config_records_everything_needed_to_repeat_the_run(tiny_run):
    config = json.loads((tiny_run / "config.json").read_text())
    args, _ = ppo.parse_args([*TINY_RUN, "--out", str(tiny_run)])
    assert config["args"] == json.loads(json.dumps(asdict(args)))
    tree = PegInHoleEnv.resolve_config(**config["env_kwargs"])
    assert config["env_config"] == to_dict(tree)  # the whole tree
    assert config["env_config"]["mode"]["residual_bounds"] == [1.7, 1.2]
    assert config["env_kwargs"] == {
        "mode": "residual",
        "residual_parameterization": "log_euclidean",
        "residual_frame": "prior",
        "overrides": json.loads(json.dumps(version_overrides("v4"))),  # the default version
    }
    assert config["env_id"] == "PegInHole-v4"
    assert config["ppo"] == json.loads(
        json.dumps(ppo_settings(**dict(tuned_settings("residual", "floating_peg"))))
    )
    assert {"learning_rate", "n_steps", "gamma", "log_std_init", "net_arch"} <= set(config["ppo"])
    assert set(config["versions"]) == {"python", *PACKAGES}
    assert config["versions"]["torch"] == importlib.metadata.version("torch")
    if shutil.which("git"):
        assert len(config["git_commit"]) == 40 and isinstance(config["git_dirty"], bool)


def test_resume_continues_the_schedule_exactly(tiny_run, tmp_path):
    """A finished 2048-step run resumed up to 4096: evaluations and checkpoints at 3072 and
    4096, not at 2050, 2052, ...; the old curve points are kept as they were."""
    out = copy_run(tiny_run, tmp_path)
    before = json.loads((out / "evaluations.json").read_text())
    assert resume(out, "latest.zip", 4096) == 0
    assert json.loads((out / "results.json").read_text())["timesteps"] == 4096
    assert evaluated_steps(out) == checkpointed_steps(out) == [1024, 2048, 3072, 4096]
    after = LearningCurve.from_json(json.loads((out / "evaluations.json").read_text()), out)
    assert after.up_to(2048) == LearningCurve.from_json(before, out)
    config, original = (json.loads((run / "config.json").read_text()) for run in (out, tiny_run))
    assert config["resumed_from"].endswith("latest.zip")
    assert config["ppo"] == original["ppo"]  # the checkpoint's settings, carried on

    figures = tmp_path / "eval"
    assert evaluate_script.main([str(out), "--episodes", "3", "--out", str(figures)]) == 0
    for name in ("stiffness_ellipses.png", "force_depth.png", "learning_curve.png"):
        assert (figures / name).stat().st_size > 10_000, name
    assert "| PPO residual (run) |" in (figures / "results.md").read_text()


def test_evaluate_runs_says_why_it_drew_no_learning_curve(tiny_run, tmp_path, capsys):
    """A run with no curve (shorter than its --eval-freq) gets its table and figures, and a line
    saying why ``learning_curve.png`` is missing, instead of silence."""
    out = copy_run(tiny_run, tmp_path)
    (out / "evaluations.json").unlink()
    figures = tmp_path / "eval"
    assert evaluate_script.main([str(out), "--episodes", "2", "--out", str(figures)]) == 0
    assert not (figures / "learning_curve.png").exists()
    said = capsys.readouterr().out
    assert "learning_curve.png not drawn: no run has a learning curve" in said
    assert "shorter than its --eval-freq" in said


def test_evaluate_runs_without_a_run_tables_the_version_asked_for(tmp_path):
    """No run given: the reference rows are the default version's (v4), or ``--version``'s."""
    tables = {}
    for version in ("v4", "v3"):
        out = tmp_path / version
        argv = ["--episodes", "2", "--out", str(out)]
        argv += [] if version == "v4" else ["--version", "v3"]
        assert evaluate_script.main(argv) == 0
        tables[version] = json.loads((out / "results.json").read_text())["summaries"]
    assert [s["policy"] for s in tables["v4"]] == [s["policy"] for s in tables["v3"]]
    assert tables["v4"] != tables["v3"]  # the same episodes, another task


def test_resume_from_an_earlier_checkpoint_counts_no_point_twice(tiny_run, tmp_path):
    """Resumed from step 1024 of a run that went on to 2048: the old 2048 point belongs to the
    training being redone, so it is replaced, not kept beside the new one."""
    out = copy_run(tiny_run, tmp_path)
    before = json.loads((out / "evaluations.json").read_text())
    assert resume(out, "step_1024.zip", 2048) == 0
    after = json.loads((out / "evaluations.json").read_text())
    assert after["timesteps"] == [1024, 2048]
    assert all(after[name][0] == before[name][0] for name in CURVE_COLUMNS)


def test_ctrl_c_saves_checkpoint_and_results_then_resumes_on_schedule(tmp_path, monkeypatch):
    original = PPO.learn

    def interrupted_learn(self, total_timesteps, **kwargs):
        original(self, 1024, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(PPO, "learn", interrupted_learn)
    out = tmp_path / "run"
    assert ppo.main([*TINY_RUN, "--out", str(out)]) == 130
    assert (out / "checkpoints" / "interrupted.zip").exists()
    results = json.loads((out / "results.json").read_text())
    assert results["interrupted"] and results["stopped_by"] == "SIGINT"
    assert results["timesteps"] == 1024
    monkeypatch.undo()
    assert resume(out, "interrupted.zip", 2048) == 0
    assert evaluated_steps(out) == checkpointed_steps(out) == [1024, 2048]


@pytest.mark.integration
def test_sigterm_saves_checkpoint_and_results_then_resumes_on_schedule(tmp_path):
    """A real SIGTERM to ``python train/ppo.py`` once it has evaluated: exit code 143 after the
    checkpoint and the results are saved; resumed, the schedule goes on from where it stopped
    (mid-rollout) and no point is repeated."""
    out = tmp_path / "run"
    child = start_script(
        "ppo.py", [*TINY_RUN, "--total-timesteps", "1000000", "--out", str(out)], tmp_path
    )
    child.wait_until(lambda: (out / "evaluations.json").exists(), "a first evaluation")
    child.proc.send_signal(signal.SIGTERM)
    assert child.proc.wait(timeout=120) == 143
    assert "Traceback" not in child.err.read_text()
    assert "SIGTERM at" in child.out.read_text()
    stopped = json.loads((out / "checkpoints" / "interrupted.json").read_text())["num_timesteps"]
    results = json.loads((out / "results.json").read_text())
    assert results["interrupted"] and results["stopped_by"] == "SIGTERM"
    assert results["timesteps"] == stopped and 1024 <= stopped < 1_000_000
    assert evaluated_steps(out) == schedule(stopped)

    total = next_multiple(stopped, EVERY) + EVERY
    assert resume(out, "interrupted.zip", total) == 0
    last = json.loads((out / "results.json").read_text())["timesteps"]
    assert last >= total
    assert evaluated_steps(out) == checkpointed_steps(out) == schedule(last)


@pytest.mark.integration
@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "kill-group"])
def test_a_signal_to_the_whole_group_stops_a_subprocess_run_cleanly(stop, tmp_path):
    """Ctrl-C in a terminal, or ``kill -TERM -PGID``, reaches the SubprocVecEnv workers too: they
    leave the stop to the parent, which saves its checkpoint and results and closes them; no
    worker is left behind and nothing crashes on a dead pipe."""
    out = tmp_path / "run"
    child = start_script(
        "ppo.py",
        [*TINY_RUN, "--total-timesteps", "1000000", "--subprocess", "--out", str(out)],
        tmp_path,
        own_group=True,
    )
    child.wait_until(lambda: (out / "evaluations.json").exists(), "a first evaluation")
    os.killpg(child.proc.pid, stop)
    assert child.proc.wait(timeout=120) == 128 + stop
    assert "Traceback" not in child.err.read_text(), child.err.read_text()[-2000:]
    assert (out / "checkpoints" / "interrupted.zip").exists()
    results = json.loads((out / "results.json").read_text())
    assert results["interrupted"] and results["stopped_by"] == signal.Signals(stop).name
    assert group_ends(child.proc.pid, within=30.0), "a worker outlived the run"


def test_sigterm_during_the_final_evaluation_waits_for_the_results(tmp_path, monkeypatch):
    """A real SIGTERM while the finished run is being evaluated: the results are still written and
    the run exits 143 (without the guard the default handler killed it with no results)."""
    original = ppo.evaluate_run

    def evaluate_then_signalled(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGTERM)
        return original(*args, **kwargs)

    monkeypatch.setattr(ppo, "evaluate_run", evaluate_then_signalled)
    before = signal.getsignal(signal.SIGTERM)  # SIG_DFL, or what an earlier test (Ray) installed
    out = tmp_path / "run"
    assert ppo.main([*TINY_RUN, "--out", str(out)]) == 143
    results = json.loads((out / "results.json").read_text())
    assert results["timesteps"] >= 2048 and results["summaries"]
    assert signal.getsignal(signal.SIGTERM) is before  # the guard is removed again


def test_config_repeats_the_run(tiny_run, tmp_path):
    """``--config`` of a finished run, with a shorter budget given after it: the same first
    evaluation (same success rate, same mean return on the evaluation episodes)."""
    repeat = tmp_path / "repeat"
    argv = ["--config", str(tiny_run / "config.json"), "--total-timesteps", "1024"]
    assert ppo.main([*argv, "--out", str(repeat)]) == 0
    first, again = (
        json.loads((run / "evaluations.json").read_text()) for run in (tiny_run, repeat)
    )
    assert again["timesteps"][0] == first["timesteps"][0] == 1024
    assert all(again[name][0] == first[name][0] for name in CURVE_COLUMNS)
    original, repeated = (
        json.loads((run / "config.json").read_text()) for run in (tiny_run, repeat)
    )
    assert repeated["args"] == original["args"] | {"out": str(repeat), "total_timesteps": 1024}
    assert repeated["ppo"] == original["ppo"]


def test_config_values_are_read_back_and_flags_override_them(tmp_path):
    config = tmp_path / "config.json"
    config.write_text(
        json.dumps({"args": {"mode": "scratch", "seed": 7, "beta": 2}, "ppo": {"n_steps": 256}})
    )
    args, settings = ppo.parse_args(["--config", str(config), "--seed", "3"])
    assert (args.mode, args.seed, args.beta) == ("scratch", 3, 2)
    # a config's PPO settings over the mode's tuned ones (a run's config records them all)
    assert settings == ppo_settings(**(TUNED.get("scratch", {}) | {"n_steps": 256}))


@pytest.mark.slow
def test_short_training_learns_something_measurable(tmp_path):
    """150k steps of residual PPO beat the pure model on the same 100 evaluation episodes.

    The study's residual curves (10 seeds) stand 10-24 points above their start at 150k; 60k
    was too early to tell learning from binomial noise on another machine's arithmetic.
    """
    out = tmp_path / "learn"
    code = ppo.main(
        [
            "--total-timesteps",
            "150000",
            "--eval-episodes",
            "100",
            "--eval-freq",
            "75000",
            "--out",
            str(out),
            "--no-progress-bar",
        ]
    )
    assert code == 0
    summaries = json.loads((out / "results.json").read_text())["summaries"]
    learned, pure = summaries[0]["success_rate"], summaries[1]["success_rate"]
    assert learned >= pure + 0.05, (learned, pure)


def test_runs_before_v3_read_as_the_eigen_residual(tmp_path):
    """v2 recorded a residual run's kwargs without ``residual_parameterization``: they are the
    eigen residual's (v3's default is the log-Euclidean one), for a checkpoint and a config."""
    from train.checkpoints import before_v3

    v2 = {"mode": "residual", "residual_rotation": True, "beta": 1.0, "max_rotation": 0.6}
    assert before_v3(v2)["residual_parameterization"] == "eigen"
    assert before_v3({"mode": "scratch"}) == {"mode": "scratch"}
    v3 = {"mode": "residual", "residual_parameterization": "log_euclidean"}
    assert before_v3(v3) == v3
    path = tmp_path / "config.json"
    path.write_text(json.dumps({"args": {"mode": "residual", "seed": 3}}))
    args, _ = ppo.read_config(path)
    assert args["residual_parameterization"] == "eigen"
