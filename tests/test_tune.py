"""The tuning protocol: its rule, its seeds and episodes, and what it writes."""

import json

import pytest

from agents.evaluation import CALIBRATION_SEED_OFFSET, SET_SIZE
from train import benchmark, tune
from train.cli import RunError
from train.learners import LEARNERS
from train.study_runs import RunSpec, is_complete
from train.tuned_choices import read_tuned, tuned_settings


def test_the_rule_scores_the_last_two_curve_points_and_keeps_the_first_of_equal_settings():
    # the end and one interval before it (a run ends past its budget, with a point there)
    record = {"timesteps": [0, 100, 200, 210], "success_rate": [0.0, 0.2, 0.4, 0.6]}
    assert tune.run_score(record, 100) == pytest.approx(0.4)  # 210 and 100
    assert tune.run_score(record, 10) == pytest.approx(0.5)  # 210 and 200
    assert tune.setting_score([0.2, 0.5, 0.8]) == pytest.approx(0.5)  # 3 seeds: IQM is the mean
    rows = [{"tag": "a", "score": 0.4}, {"tag": "b", "score": 0.6}, {"tag": "c", "score": 0.6}]
    assert tune.choose(rows)["tag"] == "b"


def test_a_setting_scales_the_rotation_noise_like_the_default():
    tag, ppo = tune.setting(0.6, 1e-3)
    assert tag == "n0.6-lr0.001"
    assert dict(ppo) == {"noise_log_stiffness": 0.6, "noise_rotation": 0.36, "learning_rate": 1e-3}


def test_a_run_with_settings_needs_a_tag_and_its_key_names_it(tmp_path):
    tiny = dict(budget=1024, eval_interval=512, eval_episodes=2, final_episodes=0, n_envs=2)
    with pytest.raises(RunError, match="tag"):
        RunSpec("scratch", 0, ppo=(("learning_rate", 1e-3),), **tiny)
    with pytest.raises(RunError, match="eval_set"):
        RunSpec("scratch", 0, eval_set="training", **tiny)
    spec = RunSpec("scratch", 3, ppo=(("learning_rate", 1e-3),), tag="lr", **tiny)
    assert spec.key == "scratch-lr-s3"
    assert spec.ppo_overrides() == {"learning_rate": 1e-3}
    assert not is_complete(tmp_path, spec)


@pytest.mark.integration
def test_a_tiny_tuning_trains_on_tuning_seeds_and_reads_calibration_episodes_only(tmp_path):
    out = tmp_path / "tuning"
    argv = [
        *("--learners", "residual-prior-axes", "--seeds", "1", "--budget", "2048"),
        *("--eval-interval", "1024", "--eval-episodes", "2", "--noise", "0.15", "1.2"),
        *("--learning-rates", "1e-3", "--workers", "1", "--out", str(out)),
    ]
    assert tune.main(argv) == 0
    result = json.loads((out / "tuning.json").read_text())
    rows = result["rows"]["residual-prior-axes"]
    assert [(r["noise_log_stiffness"], r["learning_rate"]) for r in rows][:2] == [
        (0.15, 3e-4),
        (1.2, 3e-4),
    ]
    assert rows[2]["learning_rate"] == 1e-3
    assert rows[2]["noise_log_stiffness"] == tune.choose(rows[:2])["noise_log_stiffness"]
    assert result["choice"]["residual-prior-axes"] == tune.choose(rows)
    stored = tmp_path / "stored"  # tuned.json is what train/tuned/<robot>.json holds
    stored.mkdir()
    (stored / "floating_peg.json").write_text((out / "tuned.json").read_text())
    assert read_tuned(stored) == {"floating_peg": {"residual-prior-axes": tune.choose(rows)["ppo"]}}
    curves = sorted((out / "runs").glob("*/curve.json"))
    assert len(curves) == 3
    for path in curves:
        curve = json.loads(path.read_text())
        assert curve["spec"]["seed"] == tune.TUNING_SEED0
        assert curve["final"] is None  # no evaluation episode seen
        low, high = curve["eval_seeds"]
        assert CALIBRATION_SEED_OFFSET <= low <= high < CALIBRATION_SEED_OFFSET + SET_SIZE
    stamps = [path.stat().st_mtime_ns for path in curves]
    assert tune.main(argv) == 0  # the same command again skips the finished runs
    assert [path.stat().st_mtime_ns for path in curves] == stamps
    assert "| residual-prior-axes | 1.2 |" in (out / "tuning.md").read_text()


def test_tuning_refuses_learners_with_action_unit_noise_and_too_short_budgets():
    with pytest.raises(RunError, match="action units"):
        tune.parse_args(["--learners", "scratch-action-noise"])
    with pytest.raises(RunError, match="--budget"):
        tune.parse_args(["--budget", "1000", "--eval-interval", "1000"])


def test_controls_run_at_their_partners_tuned_setting():
    assert LEARNERS["residual-shuffled"].tuned_as == "residual"
    assert tuned_settings("residual-shuffled", "floating_peg") == tuned_settings(
        "residual", "floating_peg"
    )
    with pytest.raises(RunError, match="no tuned setting"):
        tuned_settings("scratch-action-noise", "floating_peg")
    args = benchmark.parse_args(["--learners", "residual", "scratch-action-noise"])
    assert args.tuned  # on by default, as train/ppo.py's
    assert benchmark.run_settings(args) == {  # the untuned learner at the equal defaults
        "residual": (tuned_settings("residual", "floating_peg"), "tuned"),
        "scratch-action-noise": ((), ""),
    }
    args = benchmark.parse_args(["--learners", "residual", "--no-tuned"])
    assert benchmark.run_settings(args) == {"residual": ((), "")}


def test_a_robot_takes_its_own_tuning_or_names_whose_it_takes(monkeypatch):
    """The stored tuning is per robot: a robot without one runs at the equal defaults, not
    silently at the floating peg's choices, and naming it as the tuning's robot is refused; a
    study that takes another robot's choices says so in its runs' keys."""
    from train import tuned_choices

    stored = {"floating_peg": tuned_choices.TUNED_BY_VERSION["v3"]["floating_peg"]}
    monkeypatch.setitem(tuned_choices.TUNED_BY_VERSION, "v3", stored)  # the arm not tuned
    with pytest.raises(RunError, match="robot 'arm' has no stored tuning on v3"):
        tuned_settings("residual", "arm")
    args = benchmark.parse_args(["--robot", "arm", "--learners", "residual", "scratch"])
    assert benchmark.run_settings(args) == {"residual": ((), ""), "scratch": ((), "")}
    with pytest.raises(RunError, match="robot 'arm' has no stored tuning"):
        benchmark.parse_args(["--tuned-on", "arm"])
    assert tuned_choices.tuned_learner_of({"robot": "arm"}) is None
    pair = ["--learners", "residual", "scratch", "--tuned"]
    args = benchmark.parse_args([*pair, "--robot", "arm", "--tuned-on", "floating_peg"])
    assert args.tuned_on == "floating_peg"
    assert benchmark.parse_args(pair).tuned_on == "floating_peg"  # --robot's own
    assert benchmark.tuning_tag(True, "floating_peg", "floating_peg") == "tuned"
    assert benchmark.tuning_tag(True, "floating_peg", "arm") == "tuned-floating_peg"
    assert benchmark.tuning_tag(False, "arm", "arm") == ""


def test_a_control_changes_its_partners_tuned_setting_only_where_it_says():
    partner, control = (
        dict(tuned_settings("scratch", "floating_peg")),
        dict(tuned_settings("scratch-low-lr", "floating_peg")),
    )
    assert control["learning_rate"] == 3e-4 != partner["learning_rate"]
    assert {k: v for k, v in control.items() if k != "learning_rate"} == {
        k: v for k, v in partner.items() if k != "learning_rate"
    }


def test_stored_tuning_choices_are_checked(tmp_path):
    (tmp_path / "arm.json").write_text('{"robot": "floating_peg", "learners": {}}')
    with pytest.raises(RunError, match="not the file's 'arm'"):
        read_tuned(tmp_path)
    (tmp_path / "arm.json").write_text('{"robot": "arm", "learners": {"nope": {"ppo": {}}}}')
    with pytest.raises(RunError, match="learner 'nope'"):
        read_tuned(tmp_path)
    entry = '{"scratch": {"ppo": {"learning_rat": 0.001}}}'
    (tmp_path / "arm.json").write_text('{"robot": "arm", "learners": ' + entry + "}")
    with pytest.raises(RunError, match="learning_rat"):
        read_tuned(tmp_path)
