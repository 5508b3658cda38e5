"""A study and a tuning on a task version: each version's runs keep their own keys, best
constant and stored tuning, and a version without its own is refused or said, never silently
given another version's."""

import json

import numpy as np
import pytest

from train import benchmark, ppo, tune, tuned_choices
from train.cli import RunError
from train.stored import (
    BEST_CONSTANT,
    BEST_CONSTANTS_BY_VERSION,
    best_constant,
    non_learned_entries,
)
from train.study_runs import RunSpec, curve_path, is_complete

TINY = dict(budget=1024, eval_interval=512, eval_episodes=2, final_episodes=2, n_envs=2)


def test_a_v4_run_trains_on_v4_and_builds_on_v4s_best_constant():
    v4 = RunSpec("residual-best-constant", 0, version="v4", robot="arm", **TINY)
    assert v4.key == "residual-best-constant-v4-s0"  # apart from the v3 run of the same seed
    assert v4.run_config().env.version == "v4"
    np.testing.assert_array_equal(v4.env_kwargs()["constant_stiffness"], best_constant("arm", "v4"))
    v3 = RunSpec("residual-best-constant", 0, **TINY)
    assert v3.key == "residual-best-constant-s0"
    np.testing.assert_array_equal(v3.env_kwargs()["constant_stiffness"], BEST_CONSTANT)
    assert not np.allclose(best_constant("floating_peg", "v4"), BEST_CONSTANT)
    scratch = RunSpec("scratch-best-constant", 0, version="v4", **TINY)
    np.testing.assert_array_equal(
        scratch.env_kwargs()["origin_stiffness"], best_constant("floating_peg", "v4")
    )
    # A learner that does not build on the constant has the same env on both, but its task.
    assert RunSpec("residual", 0, version="v4", **TINY).env_kwargs() == (
        RunSpec("residual", 0, **TINY).env_kwargs()
    )
    with pytest.raises(RunError, match="version must be one of"):
        RunSpec("residual", 0, version="v9", **TINY)


def test_a_version_without_its_own_best_constant_is_refused(monkeypatch):
    monkeypatch.setitem(BEST_CONSTANTS_BY_VERSION, "v4", {"arm": best_constant("arm", "v4")})
    with pytest.raises(RunError, match="'floating_peg' has no stored best constant on v4"):
        RunSpec("residual-best-constant", 0, version="v4", **TINY)
    RunSpec("residual", 0, version="v4", **TINY)  # a learner without the constant runs
    assert all(entry.name != "best constant" for entry in non_learned_entries("floating_peg", "v4"))
    assert sum(entry.name == "best constant" for entry in non_learned_entries("arm", "v4")) == 1


def test_the_study_rows_best_constant_is_the_versions():
    rows = {entry.name: entry for entry in non_learned_entries("floating_peg", "v4")}
    np.testing.assert_array_equal(
        rows["best constant"].stiffness, np.array(best_constant("floating_peg", "v4"))
    )
    v3 = {entry.name: entry for entry in non_learned_entries("floating_peg", "v3")}
    np.testing.assert_array_equal(v3["best constant"].stiffness, np.array(BEST_CONSTANT))


def test_a_curve_written_before_versions_is_v3s(tmp_path):
    spec = RunSpec("residual", 0, **TINY)
    recorded = {k: v for k, v in spec.settings().items() if k != "version"}
    curve_path(tmp_path, spec).parent.mkdir(parents=True)
    curve_path(tmp_path, spec).write_text(json.dumps({"spec": recorded}))
    assert is_complete(tmp_path, spec)
    v4 = RunSpec("residual", 0, version="v4", **TINY)
    assert spec.settings() | {"version": "v4"} == v4.settings()
    assert not is_complete(tmp_path, v4)


def test_a_v4_study_takes_v4s_tuning_or_none(monkeypatch):
    """v4 has no stored tuning yet: its study runs at the equal defaults and says so, and its
    folder is its own; once a v4 tuning is stored, its runs take it, not v3's."""
    args = benchmark.parse_args(["--version", "v4", "--learners", "residual", "scratch"])
    assert args.out == "results/benchmark-v4"
    assert benchmark.parse_args([]).out == "results/benchmark"
    assert benchmark.run_settings(args) == {"residual": ((), ""), "scratch": ((), "")}
    with pytest.raises(RunError, match="no stored tuning on v4"):
        benchmark.parse_args(["--version", "v4", "--tuned-on", "floating_peg"])
    v4_tuning = {"floating_peg": {"scratch": {"learning_rate": 1e-3, "noise_log_stiffness": 0.6}}}
    monkeypatch.setitem(tuned_choices.TUNED_BY_VERSION, "v4", v4_tuning)
    settings = benchmark.run_settings(args)
    assert settings["residual"] == ((), "")  # v4's tuning has no residual; v3's is not taken
    ppo_of_scratch, tag = settings["scratch"]
    assert dict(ppo_of_scratch) == v4_tuning["floating_peg"]["scratch"] and tag == "tuned"
    spec = RunSpec("scratch", 0, version="v4", ppo=ppo_of_scratch, tag=tag, **TINY)
    assert spec.key == "scratch-tuned-v4-s0"
    run = ppo.parse_args(["--version", "v4", "--mode", "scratch"])
    assert run[1]["learning_rate"] == 1e-3
    assert ppo.settings_origin(run[0]) == (
        "tuned for scratch on floating_peg (train/tuned/v4/floating_peg.json)"
    )
    residual = ppo.parse_args(["--version", "v4"])[0]  # no v4 learner with its action space
    assert "no learner tuned on floating_peg has this action space" in (
        ppo.settings_origin(residual)
    )


def test_a_stored_tuning_is_read_as_its_versions(tmp_path):
    (tmp_path / "arm.json").write_text('{"robot": "arm", "learners": {}}')
    assert tuned_choices.read_tuned(tmp_path) == {"arm": {}}  # no version: v3's, the first
    with pytest.raises(RunError, match="version 'v3' is not 'v4'"):
        tuned_choices.read_tuned(tmp_path, "v4")
    (tmp_path / "arm.json").write_text('{"robot": "arm", "version": "v4", "learners": {}}')
    assert tuned_choices.read_tuned(tmp_path, "v4") == {"arm": {}}


def test_a_v4_tuning_runs_on_v4_and_records_its_version():
    args = tune.parse_args(["--version", "v4", "--learners", "scratch"])
    assert args.out == "results/tuning-v4"
    specs = tune.specs_for(args, "scratch", 0.3, 3e-4)
    assert {spec.version for spec in specs} == {"v4"}
    assert all(spec.key.endswith(f"-v4-s{spec.seed}") for spec in specs)
    record = tune.tuned_record(args, {"scratch": {"ppo": {}, "score": 0.5}}, ["--version", "v4"])
    assert record["version"] == "v4" and record["robot"] == "floating_peg"


@pytest.mark.integration
def test_a_tiny_v4_study_runs_v4_and_says_so(tmp_path):
    out = tmp_path / "study"
    argv = [
        *("--version", "v4", "--learners", "residual-best-constant", "--seeds", "1"),
        *("--budget", "512", "--eval-interval", "512", "--eval-episodes", "2"),
        *("--final-episodes", "2", "--workers", "1", "--reps", "100", "--out", str(out)),
    ]
    assert benchmark.main(argv) == 0
    study = json.loads((out / "study.json").read_text())
    assert study["settings"]["version"] == "v4"
    run = study["runs"]["residual-best-constant-v4-s0"]
    assert run["spec"]["version"] == "v4"
    assert (out / "report.md").read_text().count("Task v4 on the floating_peg") == 1


def test_a_folder_holding_another_versions_study_is_refused(tmp_path, capsys):
    """An explicit ``--out`` shared by two versions would overwrite the first one's study.json
    and report: refused before any run, naming the folder and both versions."""
    (tmp_path / "study.json").write_text(json.dumps({"settings": {"robot": "floating_peg"}}))
    argv = ["--version", "v4", "--learners", "residual", "--seeds", "1", "--out", str(tmp_path)]
    assert benchmark.main(argv) == 2
    said = capsys.readouterr().err
    assert f"--out {tmp_path} holds a v3 study.json" in said and "--version v4" in said
    assert not (tmp_path / "runs").exists()
    (tmp_path / "tuning.json").write_text(json.dumps({"settings": {"version": "v4"}}))
    assert tune.main(["--version", "v3", "--learners", "scratch", "--out", str(tmp_path)]) == 2
    assert "holds a v4 tuning.json" in capsys.readouterr().err
