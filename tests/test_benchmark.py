"""The benchmark study: resumable results folder, statistics, local pool and a real Ray instance."""

from __future__ import annotations

import json
import os
import signal

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.conftest import start_script
from train import benchmark
from train.analysis import analyse, probability_of_improvement, steps_to_target
from train.cli import RunError
from train.study_report import late_gain
from train.study_runs import RunSpec, curve_path, execute, is_complete

TINY = dict(budget=1024, eval_interval=512, eval_episodes=3, final_episodes=4, n_envs=2)


def test_steps_to_target():
    steps = np.array([0, 10, 20, 30])
    assert steps_to_target(steps, np.array([0.1, 0.5, 0.85, 0.9])) == 20
    assert steps_to_target(steps, np.array([0.1, 0.5, 0.6, 0.7])) is None


def test_late_gain_is_the_rise_over_the_last_window():
    curve = {"steps": [0, 100, 200, 300, 301], "iqm": [0.1, 0.3, 0.5, 0.55, 0.56]}
    assert late_gain(curve, 100) == pytest.approx(0.06)  # 301 vs 200
    assert late_gain(curve, 200) == pytest.approx(0.26)  # 301 vs 100
    assert np.isnan(late_gain(curve, 1000))


@settings(max_examples=60, deadline=None)
@given(
    st.integers(1, 7),
    st.integers(1, 7),
    st.integers(1, 3),
    st.lists(st.sampled_from([0.0, 0.25, 0.5, 0.75, 1.0]), min_size=63, max_size=63),
)
def test_probability_of_improvement_counts_what_rliable_computes(n_x, n_y, tasks, values):
    """The direct count equals rliable's Mann-Whitney U (ties, equal samples and all) exactly."""
    from rliable import metrics

    x = np.reshape(values[: n_x * tasks], (n_x, tasks))
    y = np.reshape(values[n_x * tasks : (n_x + n_y) * tasks], (n_y, tasks))
    assert probability_of_improvement(x, y) == metrics.probability_of_improvement(x, y)
    assert probability_of_improvement(x, x) == 0.5


def test_the_same_records_give_the_same_cis_and_the_global_rng_is_left_alone():
    """rliable resamples from NumPy's global generator: ``analyse`` seeds it and restores it."""
    rng = np.random.default_rng(3)
    records = {
        f"{learner}-s{seed}": {
            "spec": {"learner": learner},
            "timesteps": [0, 100_000, 200_000],
            "success_rate": rng.uniform(0, 1, 3).round(2).tolist(),
            "final": {"success_rate": round(float(rng.uniform(0, 1)), 2)},
        }
        for learner in ("residual", "scratch")
        for seed in range(6)
    }
    np.random.seed(11)  # noqa: NPY002
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    first = analyse(records, {}, ("residual", "scratch"), reps=300)
    assert np.array_equal(np.random.get_state()[1], before)  # noqa: NPY002
    np.random.uniform()  # noqa: NPY002 (another global state before the second)
    assert analyse(records, {}, ("residual", "scratch"), reps=300) == first
    assert analyse(records, {}, ("residual", "scratch"), reps=300, seed=1) != first


LEVELS = {"residual": 0.9, "scratch": 0.3, "residual-shuffled": 0.3}


def known_scores(reps: int = 500) -> dict:
    """The study's statistics on 5 seeds of each of ``LEVELS``' learners, known final levels."""
    records = {}
    for learner, level in LEVELS.items():
        for seed in range(5):
            final = level + 0.01 * seed
            records[f"{learner}-s{seed}"] = {
                "spec": {"learner": learner},
                "timesteps": [0, 100_000, 200_000],
                "success_rate": [0.2, 0.5 * level + 0.1 * seed / 5, final],
                "final": {"success_rate": final},
            }
    return analyse(records, {"pure model": 0.5, "expert replay": 0.95}, tuple(LEVELS), reps=reps)


def test_statistics_on_known_scores():
    report = known_scores()
    assert report["final_iqm"]["residual"]["iqm"] == pytest.approx(0.92, abs=0.02)
    low, high = report["final_iqm"]["residual"]["ci"]
    assert low <= 0.92 <= high
    poi = report["probability_of_improvement"]
    assert poi["residual > scratch"]["p"] == 1.0
    assert poi["residual > residual-shuffled"]["p"] == 1.0
    assert "information" in poi["residual > residual-shuffled"]["question"]
    assert poi["residual > pure model"]["p"] == 1.0
    assert "residual > prior" not in poi  # only the pairs whose two learners ran
    assert report["steps_to_target"]["residual"]["0.8"]["runs_reaching"] == 5
    assert report["steps_to_target"]["scratch"]["0.8"]["iqm_curve"] is None
    assert report["steps_to_target"]["scratch"]["0.5"]["iqm_curve"] is None
    assert report["steps_to_target"]["residual"]["0.8"]["success"] == pytest.approx(0.76)
    # the early pair reads the curves at 100k; the gap is (x - pure) / (expert - pure)
    assert poi["residual > scratch at 100k (curve)"]["p"] == 1.0
    gap = report["gap_recovered"]["residual"]
    iqm = report["final_iqm"]["residual"]["iqm"]
    assert gap["final"] == pytest.approx((iqm - 0.5) / 0.45)
    assert gap["early"] == pytest.approx((report["curves"]["residual"]["iqm"][1] - 0.5) / 0.45)
    assert report["gap_recovered"]["scratch"]["final"] < 0  # below the pure model
    # AUC: the trapezoid of the IQM curve over its span, here two equal intervals
    curve = report["curves"]["scratch"]["iqm"]
    assert report["auc"]["scratch"] == pytest.approx((curve[0] + 2 * curve[1] + curve[2]) / 4)


def test_early_pairs_are_read_at_each_curve_point_before_the_budget():
    """A 1M study gets the pairs at 100k and 300k on the curve; a 300k study only at 100k (its
    300k is the final evaluation's)."""

    def records(budget: int) -> dict:  # the last curve point one rollout past the budget
        steps = [0, 100_000, 200_000, 300_000] + ([budget] if budget > 300_000 else [])
        steps.append(budget + 1_472)
        return {
            f"{learner}-s{seed}": {
                "spec": {"learner": learner, "budget": budget},
                "timesteps": steps,
                "success_rate": [level * (i + 1) / len(steps) for i in range(len(steps))],
                "final": {"success_rate": level},
            }
            for learner, level in (("residual", 0.9), ("scratch-low-lr", 0.5))
            for seed in range(3)
        }

    for last, expected in ((300_000, {"100k"}), (1_000_000, {"100k", "300k"})):
        poi = analyse(records(last), {}, ("residual", "scratch-low-lr"), reps=200)
        names = {n for n in poi["probability_of_improvement"] if n.endswith("(curve)")}
        assert names == {f"residual > scratch-low-lr at {k} (curve)" for k in expected}
        assert all(poi["probability_of_improvement"][n]["p"] == 1.0 for n in names)


def test_learners_set_up_their_controls():
    """Every learner's env has what its record says, read from the env itself: its mode, each env
    option at its path of the env's tree, a prior that is the episode's own ``K_hat`` exactly when
    its stiffness source is ``own`` (a control's is not), the constant of a constant source at
    every step, an origin that ``a = 0`` commands; its PPO options are settings PPO takes."""
    from agents.ppo import ppo_settings
    from envs import PegInHoleEnv
    from envs.config import FLAT_PATHS
    from train.learners import LEARNERS

    for name, learner in LEARNERS.items():
        env = PegInHoleEnv(**learner.env_kwargs())
        env.reset(seed=3)
        assert env.mode == learner.mode, name
        options = {key: value for key, value in learner.env_kwargs().items() if key != "mode"}
        for key, value in options.items():
            node = env.config
            for part in FLAT_PATHS[key].split("."):
                node = getattr(node, part)
            np.testing.assert_array_equal(node, value, err_msg=f"{name}: {key}")
        steps = range(0, env.n_steps + 1, 10)
        prior, episodes = env.prior_schedule, env.episode.prior
        own = all(np.allclose(prior.matrix(k), episodes.matrix(k), rtol=1e-9) for k in steps)
        assert own == (options.get("stiffness_source", "own") == "own"), name
        if options.get("stiffness_source") == "constant":
            for k in (0, env.n_steps // 2, env.n_steps):
                np.testing.assert_allclose(
                    env.prior_schedule.matrix(k), options["constant_stiffness"], rtol=1e-9
                )
        if "origin_stiffness" in options:
            action = env.stiffness_to_action(np.array(options["origin_stiffness"]))
            np.testing.assert_allclose(action, 0.0, atol=1e-6, err_msg=name)
        settings = ppo_settings(**dict(learner.ppo))  # an unknown option is refused
        assert all(settings[key] == value for key, value in learner.ppo), name
    with pytest.raises(RunError, match="learner must be one of .*got 'bogus'"):
        RunSpec("bogus", 0, **TINY)


def test_the_figures_draw_one_row_and_one_coloured_curve_per_learner(tmp_path):
    """The report's figures (``write_figures``, what the study writes after its runs): the final
    scores one row per learner, each learner's learning curve in its own colour."""
    import matplotlib.colors
    import matplotlib.image

    from train.learners import LEARNERS
    from train.study_report import write_figures

    write_figures(known_scores(reps=200), tmp_path)
    final = matplotlib.image.imread(tmp_path / "final_iqm.png")
    assert final.shape[:2] == (round(110 * (2.2 + 0.4 * len(LEVELS))), 660)  # 110 dpi
    curves = matplotlib.image.imread(tmp_path / "sample_efficiency.png")[..., :3]
    for learner in LEVELS:
        colour = np.array(matplotlib.colors.to_rgb(LEARNERS[learner].colour))
        assert np.any(np.all(np.abs(curves - colour) < 0.02, axis=-1)), learner
    assert (tmp_path / "probability_of_improvement.png").stat().st_size > 0


def test_a_study_run_trains_in_its_process_and_writes_its_curve(tmp_path):
    """``train_and_evaluate``, what each pool worker or Ray task runs, on a budget of seconds
    here: its curve is evaluated every ``eval_interval`` from step 0 and written whole; a run
    stopped on request returns ``None`` and leaves no curve (half finished, to be redone)."""
    import torch

    from train.callbacks import LearningCurve
    from train.study_runs import train_and_evaluate

    spec = RunSpec("residual", 0, **TINY)
    threads = torch.get_num_threads()
    try:
        record = train_and_evaluate(spec, str(tmp_path))
        stopped = RunSpec("scratch", 0, **TINY)
        assert train_and_evaluate(stopped, str(tmp_path), lambda: True) is None
    finally:
        torch.set_num_threads(threads)  # a run takes one thread, as a worker does
    assert record["timesteps"] == [0, 512, 1024] and record["pid"] == os.getpid()
    assert all(0.0 <= rate <= 1.0 for rate in record["success_rate"])
    assert record["final"]["episodes"] == TINY["final_episodes"]
    assert is_complete(tmp_path, spec)
    assert json.loads(curve_path(tmp_path, spec).read_text()) == json.loads(json.dumps(record))
    curve = LearningCurve.from_json(record, "record")  # the record holds the curve's one shape
    assert {key: record[key] for key in curve.to_json()} == curve.to_json()
    assert not is_complete(tmp_path, stopped) and not curve_path(tmp_path, stopped).exists()


def test_a_learner_is_one_record_that_the_study_its_statistics_and_tuning_read():
    """A learner's colour, group, pairs and tuning are its record's: every record has a colour
    of its own (matplotlib's cycle would repeat after ten), the study's default learners are the
    records of its groups, its pairs those the records list, and a record that names a learner
    it does not compare, or two learners sharing a colour, is refused."""
    from train.benchmark_figures import colour_of
    from train.learner_record import Learner
    from train.learners import LEARNERS, PAIRS, STUDY, TUNED_LEARNERS

    colours = [colour_of(name) for name in LEARNERS]
    assert None not in colours and len(set(colours)) == len(colours)
    assert benchmark.parse_args([]).learners == list(STUDY)
    assert {LEARNERS[name].group for name in STUDY} == {"main", "control", "extra"}
    assert all(
        pair.key in {p.key for p in LEARNERS[pair.second].comparisons}
        or pair.key in {p.key for p in LEARNERS[pair.first].comparisons}
        for pair in PAIRS
    )
    from train import tune

    assert tune.parse_args([]).learners == list(TUNED_LEARNERS)
    with pytest.raises(ValueError, match="does not compare it"):
        Learner("x", "scratch", "red", "extra", pairs=("residual > scratch: ?",))
    with pytest.raises(ValueError, match="group must be one of"):
        Learner("x", "scratch", "red", "bogus")


@pytest.mark.integration
def test_rerun_skips_complete_runs_and_redoes_half_finished_ones(tmp_path):
    specs = [RunSpec("residual", 0, **TINY), RunSpec("scratch", 0, **TINY)]
    first = execute(specs, tmp_path, workers=2)
    assert all(is_complete(tmp_path, spec) for spec in specs)
    assert (
        first["residual-s0"]["timesteps"][0] == 0 and first["residual-s0"]["timesteps"][-1] >= 1024
    )
    clipped = first["residual-s0"]["clipped_fraction"]  # one (timesteps, fraction) per rollout
    rollout = 2 * 128  # TINY's 2 envs x PPO's n_steps
    last = first["residual-s0"]["timesteps"][-1]
    assert [t for t, _ in clipped] == list(range(rollout, last + 1, rollout))
    assert all(0.0 <= f <= 1.0 for _, f in clipped)
    # A run that died half way: its folder has a progress file but no curve.
    died = curve_path(tmp_path, specs[1])
    died.unlink()
    (died.parent / "progress.json").write_text("[]")
    kept = curve_path(tmp_path, specs[0]).read_text()
    execute(specs, tmp_path, workers=1)
    assert curve_path(tmp_path, specs[0]).read_text() == kept  # skipped, not redone
    assert is_complete(tmp_path, specs[1])
    # A different budget is a different run: it is redone, never mixed with the old one.
    assert not is_complete(tmp_path, RunSpec("residual", 0, **(TINY | {"budget": 2048})))
    with pytest.raises(ValueError, match="duplicate"):
        execute([specs[0], specs[0]], tmp_path)


@pytest.mark.integration
def test_smoke_study_end_to_end(tmp_path):
    out = tmp_path / "study"
    assert (
        benchmark.main(
            [
                "--learners",
                "residual",
                "scratch",
                "residual-shuffled",
                "scratch-best-constant",
                "--seeds",
                "2",
                "--final-episodes",
                "4",
                "--budget",
                "1024",
                "--eval-interval",
                "512",
                "--eval-episodes",
                "3",
                "--reps",
                "200",
                "--workers",
                "2",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    study = json.loads((out / "study.json").read_text())
    assert len(study["runs"]) == 8
    assert set(study["statistics"]["final_iqm"]) == {
        "residual",
        "scratch",
        "residual-shuffled",
        "scratch-best-constant",
    }
    assert all(r["timesteps"][0] == 0 and "final" in r for r in study["runs"].values())
    assert {"pure model", "expert replay", "best constant (stiffness map)"} <= set(
        study["statistics"]["references"]
    )
    for name in (
        "report.md",
        "final_iqm.png",
        "sample_efficiency.png",
        "probability_of_improvement.png",
    ):
        assert (out / name).stat().st_size > 500, name
    assert "probability of improvement" in (out / "report.md").read_text()
    clipped = study["statistics"]["clipped_fraction"]
    assert set(clipped) == set(study["statistics"]["final_iqm"])
    assert all(0.0 <= value <= 1.0 for row in clipped.values() for value in row.values())
    assert "| residual | " in (out / "report.md").read_text().split("clipped sample components")[1]


@pytest.mark.integration
@pytest.mark.parametrize("to_group", [False, True], ids=["to the parent", "to every process"])
def test_sigterm_keeps_finished_runs_and_the_rerun_redoes_the_half_finished_one(to_group, tmp_path):
    """A real SIGTERM to ``python train/benchmark.py`` (alone, as ``kill PID`` sends it, or with
    its workers, as a scheduler may) while its one worker trains the second run: the worker stops
    without writing a curve, the parent exits with 143 and the first run's curve intact; the same
    command then skips the first run and redoes the second."""
    out = tmp_path / "study"
    argv = [
        *("--learners", "residual", "--seeds", "2", "--budget", "4096", "--eval-interval", "2048"),
        *("--eval-episodes", "3", "--final-episodes", "3", "--reps", "200", "--workers", "1"),
        *("--out", str(out)),
    ]
    first, second = (out / "runs" / key for key in ("residual-tuned-s0", "residual-tuned-s1"))
    child = start_script("benchmark.py", argv, tmp_path, own_group=to_group)
    child.wait_until(lambda: (second / "progress.json").exists(), "the second run's start")
    finished = (first / "curve.json").read_bytes()
    if to_group:
        os.killpg(child.proc.pid, signal.SIGTERM)
    else:
        child.proc.send_signal(signal.SIGTERM)
    assert child.proc.wait(timeout=120) == 143
    err = child.err.read_text()
    assert "Traceback" not in err
    assert "stopped by SIGTERM: 1 of 2 runs finished" in err
    assert (first / "curve.json").read_bytes() == finished
    assert not (second / "curve.json").exists()
    assert not list(out.rglob("*.tmp")) and not (out / "study.json").exists()

    assert benchmark.main(argv) == 0
    assert (first / "curve.json").read_bytes() == finished  # skipped, not redone
    study = json.loads((out / "study.json").read_text())
    assert study["runs"]["residual-tuned-s0"] == json.loads(finished)
    assert study["runs"]["residual-tuned-s1"]["timesteps"] == [0, 2048, 4096]


@pytest.mark.integration
@pytest.mark.slow
def test_two_tiny_trainings_through_a_real_local_ray_instance(tmp_path):
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        specs = [RunSpec("residual", 0, **TINY), RunSpec("residual", 1, **TINY)]
        records = execute(specs, tmp_path, ray_address="auto")
        assert ray.is_initialized()
    finally:
        ray.shutdown()
    assert set(records) == {"residual-s0", "residual-s1"}
    assert all(is_complete(tmp_path, spec) for spec in specs)
    pids = {records[k]["pid"] for k in records}
    import os

    assert os.getpid() not in pids  # they ran in Ray workers, not here


def test_clipped_samples_count_the_components_outside_the_action_bounds():
    from types import SimpleNamespace

    import gymnasium as gym

    from train.callbacks import ClippedSamples

    recorded = {}
    actions = np.array([[[0.5, -1.5]], [[1.0, 2.0]]])  # 2 steps x 1 env x 2 components: 2 of 4 out
    model = SimpleNamespace(
        rollout_buffer=SimpleNamespace(actions=actions),
        action_space=gym.spaces.Box(-1.0, 1.0, shape=(2,)),
        num_timesteps=2,
        get_env=lambda: None,
        logger=SimpleNamespace(record=lambda key, value: recorded.update({key: value})),
    )
    callback = ClippedSamples()
    callback.init_callback(model)
    callback.on_step()  # the step count, as SB3 updates it
    callback.on_rollout_end()
    assert callback.history == [(2, 0.5)] and recorded == {"rollout/clipped_fraction": 0.5}


def test_compare_runs_tells_reproduced_runs_from_moved_ones(tmp_path, capsys):
    """``scripts/compare_runs.py``: a run equal to an earlier recording but for its process id and
    wall time is reproduced; another curve, or the same name with another spec, is not a match;
    a spec whose form changed (a key added, another renamed) is matched by learner and seed."""
    import json

    from scripts import compare_runs

    def write(folder, name, spec, success):
        run = tmp_path / folder / "runs" / name
        run.mkdir(parents=True)
        spec = {"learner": name.split("-")[0], "seed": 0} | spec
        record = {"spec": spec, "success_rate": success, "pid": hash(folder), "wall_time_s": 1}
        (run / "curve.json").write_text(json.dumps(record))

    for folder, success in (("new", [0.5, 0.9]), ("same", [0.5, 0.9]), ("moved", [0.5, 0.8])):
        write(folder, "residual-s0", {"budget": 300}, success)
    write("other_spec", "residual-s0", {"budget": 1000}, [0.1])
    write("new_form", "residual-old-name-s0", {"budget": 300, "old": 1}, [0.5, 0.9])
    write("new", "scratch-s0", {"budget": 300}, [0.2])
    folders = [tmp_path / f for f in ("same", "moved", "other_spec", "new_form")]
    found = compare_runs.compare(tmp_path / "new", folders)
    assert found == {
        "residual-s0": [("same", True, []), ("moved", False, []), ("new_form", True, ["old"])],
        "scratch-s0": [],
    }
    assert compare_runs.main([str(tmp_path / "new"), str(tmp_path / "same")]) == 0
    assert "2 runs: 1 equal" in capsys.readouterr().out
    assert compare_runs.main([str(tmp_path / "new"), str(tmp_path / "new_form")]) == 0
    assert "matched in new_form by learner and seed" in capsys.readouterr().out
    assert compare_runs.main([str(tmp_path / "new"), str(tmp_path / "nothing")]) == 2


def test_a_learning_curve_has_one_shape_that_reads_the_old_list_of_evaluations():
    """``LearningCurve`` is what a run's ``evaluations.json`` and a study run's record hold; the
    list of evaluations a run wrote before is read as the same curve, and a curve written before
    the mean return was a column reads it as NaN."""
    from train.callbacks import LearningCurve

    old = [
        {"timesteps": t, "success_rate": 0.5, "stiffness_error": 1.0, "peak_force": 2.0, "x": 3}
        for t in (0, 512)
    ]
    curve = LearningCurve.from_json(old, "old")
    record = curve.to_json()
    assert np.isnan(record.pop("mean_return")).all()
    assert record == {
        "eval_seeds": [],
        "timesteps": [0, 512],
        "success_rate": [0.5, 0.5],
        "stiffness_error": [1.0, 1.0],
        "peak_force": [2.0, 2.0],
    }
    assert LearningCurve.from_json(record, "before the mean return").timesteps == [0, 512]
    listed = [{**entry, "mean_return": -3.0} for entry in old]
    again = LearningCurve.from_json(listed, "old, with returns")
    assert again.mean_return == [-3.0, -3.0]
    assert LearningCurve.from_json(again.to_json(), "new") == again
    assert curve.up_to(100).timesteps == [0] and len(curve) == 2
    with pytest.raises(RunError, match="corrupt learning curve bad: not a column per"):
        LearningCurve.from_json({"timesteps": 3}, "bad")
