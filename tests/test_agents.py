"""Baselines, evaluation and the PPO set-up."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from stable_baselines3.common.env_util import make_vec_env

from agents.evaluation import (
    EPISODE_SETS,
    evaluate,
    evaluation_seeds,
    results_table,
    wilson_interval,
)
from agents.policies import (
    ConstantStiffnessPolicy,
    ExpertReplayPolicy,
    LearnedPolicy,
    PureModelPolicy,
    ScheduleReplayPolicy,
)
from agents.ppo import (
    N_ENVS,
    PPO_DEFAULTS,
    FreshInfoDummyVecEnv,
    make_ppo,
    make_training_env,
    ppo_settings,
)
from agents.stiffness_choices import (
    constant_entry,
    evaluate_entries,
    grid_entries,
    reference_entries,
)
from envs.tasks.peg_in_hole.config import VERSIONS
from human_prior.metrics import spd_log
from train.learners import BEST_CONSTANTS


def test_pure_model_is_zero_residual_and_replays_prior_in_other_modes():
    env = gym.make("PegInHole-v3")
    obs, _ = env.reset(seed=0)
    action, _ = PureModelPolicy(env).predict(obs)
    np.testing.assert_array_equal(action, np.zeros(6))
    scratch = gym.make("PegInHoleScratch-v3")
    obs, _ = scratch.reset(seed=0)
    prior = scratch.unwrapped.prior_stiffness
    _, _, _, _, info = scratch.step(PureModelPolicy(scratch).predict(obs)[0])
    np.testing.assert_allclose(info["stiffness"], prior, rtol=1e-5)


def test_expert_replay_commands_k_star_exactly():
    env = gym.make("PegInHoleScratch-v3")
    obs, _ = env.reset(seed=1)
    policy = ExpertReplayPolicy(env)
    for _ in range(10):
        expected = env.unwrapped.expert_stiffness
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        np.testing.assert_allclose(info["stiffness"], expected, rtol=1e-5, atol=1e-2)  # float32
        if terminated or truncated:
            break


def test_constant_policy_checks_its_matrix():
    env = gym.make("PegInHoleScratch-v3")
    with pytest.raises(ValueError, match="positive definite"):
        ConstantStiffnessPolicy(env, np.diag([1.0, -1.0, 1.0]))
    with pytest.raises(ValueError, match="3x3"):
        ConstantStiffnessPolicy(env, np.eye(2))


def test_schedule_replay_commands_each_episodes_schedule_at_its_step():
    """The schedule is built once per episode, from that episode, and read at the control step:
    replaying the episode's own ``K_hat`` this way is the pure model."""
    env = gym.make("PegInHoleScratch-v3")
    built = []

    def own_prior(unwrapped):
        built.append(unwrapped.episode)
        return np.array([unwrapped.prior_schedule.matrix(k) for k in range(unwrapped.n_steps + 1)])

    policy = ScheduleReplayPolicy(env, own_prior)
    for seed in (2, 3):
        obs, _ = env.reset(seed=seed)
        for _ in range(4):
            expected = env.unwrapped.prior_stiffness
            obs, _, _, _, info = env.step(policy.predict(obs)[0])
            np.testing.assert_allclose(info["stiffness"], expected, rtol=1e-5, atol=1e-2)
    assert len(built) == 2 and built[0] is not built[1]
    with pytest.raises(ValueError, match="not a VecEnv"):
        ScheduleReplayPolicy(make_vec_env("PegInHoleScratch-v3", n_envs=1), own_prior)


def command(venv, policy, steps=3):
    """``steps`` vectorised steps under ``policy`` from a reset: yields (actions, what each env
    was expected to command before the step, what it commanded: info['stiffness'])."""
    obs = venv.reset()
    for _ in range(steps):
        expected = {
            "expert": np.stack(venv.get_attr("expert_stiffness")),
            "prior": np.stack(venv.get_attr("prior_stiffness")),
        }
        actions, _ = policy.predict(obs)
        obs, _, _, infos = venv.step(actions)
        yield actions, expected, np.stack([info["stiffness"] for info in infos])


def test_policies_command_their_stiffness_through_a_vec_env():
    """The VecEnv path (env_method per env): a constant full matrix is commanded exactly in every
    env, the expert replay commands each env's own K_star, and the pure model in residual mode is
    a = 0 and commands each env's K_hat."""
    venv = make_vec_env("envs:PegInHoleScratch-v3", n_envs=2, seed=0)
    turn = Rotation.from_rotvec([0.3, -0.2, 0.5]).as_matrix()
    wanted = turn @ np.diag([300.0, 800.0, 3000.0]) @ turn.T
    for _, _, used in command(venv, ConstantStiffnessPolicy(venv, wanted)):
        np.testing.assert_allclose(used, np.stack([wanted, wanted]), rtol=1e-5)
    for _, expected, used in command(venv, ExpertReplayPolicy(venv)):
        np.testing.assert_allclose(used, expected["expert"], rtol=1e-5)
        assert not np.allclose(used[0], used[1])  # two episodes, two demonstrations
    residual = make_vec_env("envs:PegInHole-v3", n_envs=2, seed=0, env_kwargs={"mode": "residual"})
    for actions, expected, used in command(residual, PureModelPolicy(residual)):
        np.testing.assert_array_equal(actions, np.zeros((2, 6)))
        np.testing.assert_allclose(used, expected["prior"], rtol=1e-5)


def test_residual_ppo_starts_exactly_at_the_prior():
    venv = make_training_env({"mode": "residual"}, n_envs=1, seed=0)
    model = make_ppo(venv, seed=0)
    obs = venv.reset()
    action, _ = model.predict(obs, deterministic=True)
    np.testing.assert_array_equal(action, np.zeros((1, 6)))
    std = model.policy.log_std.exp().detach().numpy()
    # the equal default noise, 0.3 log-units and 0.18 on the couplings, in the log-Euclidean
    # residual's action units (1.7 on the diagonal, 1.2 on the couplings)
    np.testing.assert_allclose(std, [0.3 / 1.7] * 3 + [0.18 / 1.2] * 3, rtol=1e-6)
    with pytest.raises(ValueError, match="unknown PPO option"):
        make_ppo(venv, seed=0, learning_rat=1e-3)


@pytest.mark.parametrize(
    ("name", "value", "what"),
    [
        ("learning_rate", 0.0, "a number > 0"),
        ("learning_rate", float("nan"), "a number > 0"),
        ("gamma", 1.5, "in \\(0, 1\\]"),
        ("gae_lambda", -0.1, "in \\[0, 1\\]"),
        ("n_steps", 0, "a positive integer"),
        ("batch_size", 64.0, "a positive integer"),
        ("n_epochs", True, "a positive integer"),
        ("ent_coef", -0.01, ">= 0"),
        ("noise_units", "log", "'physical' or 'action'"),
        ("noise_rotation", 0.0, "a number > 0"),
        ("log_std_init", float("inf"), "a finite number"),
        ("net_arch", {"pi": [64, 0], "vf": [64]}, "positive integers"),
        ("net_arch", [64, 64], "positive integers"),
    ],
)
def test_a_bad_ppo_setting_is_refused_naming_it(name, value, what):
    """Every route to PPO's settings (a run's flags and config.json, the study's, the tuning's)
    goes through ``ppo_settings``: a bad value is refused there, by name."""
    with pytest.raises(ValueError, match=f"ppo.{name} must be .*{what}"):
        ppo_settings(**{name: value})


def test_every_default_and_stored_ppo_setting_passes_its_check():
    from agents.ppo import SETTING_CHECKS
    from train.learners import LEARNERS
    from train.tuned_choices import TUNED_BY_VERSION, tuned_settings

    assert set(SETTING_CHECKS) == set(ppo_settings())
    for learner in LEARNERS.values():
        ppo_settings(**dict(learner.ppo))
    for version, robots in TUNED_BY_VERSION.items():
        for robot, tuned in robots.items():
            for name in tuned:
                ppo_settings(**dict(tuned_settings(name, robot, version)))


def test_the_training_vec_env_steps_like_sb3s_without_copying_the_infos():
    """``FreshInfoDummyVecEnv`` returns what ``DummyVecEnv`` returns (observations, rewards,
    dones, infos with the terminal observation, through episode ends), and the info dicts it hands
    out are never written again: the next step's are new dicts."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    def make():
        return [lambda: gym.make("PegInHole-v3", mode="residual")] * 2

    ours, sb3 = FreshInfoDummyVecEnv(make()), DummyVecEnv(make())
    for venv in (ours, sb3):
        venv.seed(3)
    np.testing.assert_array_equal(ours.reset(), sb3.reset())
    actions = np.random.default_rng(0).uniform(-1, 1, (80, 2, 6))
    handed_out, ends = [], 0
    for action in actions:
        a, b = ours.step(action), sb3.step(action)
        for mine, theirs in zip(a[:3], b[:3], strict=True):
            np.testing.assert_array_equal(mine, theirs)
        assert a[3][0].keys() == b[3][0].keys()
        for mine, theirs in zip(a[3], b[3], strict=True):
            np.testing.assert_array_equal(mine["stiffness"], theirs["stiffness"])
            if "terminal_observation" in theirs:
                np.testing.assert_array_equal(
                    mine["terminal_observation"], theirs["terminal_observation"]
                )
        ends += int(a[2].sum())
        handed_out.append((a[3], [dict(info) for info in a[3]]))
    assert ends >= 2  # the episode ends were crossed
    for infos, snapshot in handed_out:  # none was changed afterwards
        for info, copy in zip(infos, snapshot, strict=True):
            assert info.keys() == copy.keys() and info["step"] == copy["step"]
    assert len({id(info) for infos, _ in handed_out for info in infos}) == 2 * len(actions)


def test_runs_with_different_seeds_train_on_disjoint_episode_streams():
    """Env ``i`` of run seed ``s`` is seeded ``s * n_envs + i``: its first episode is that of
    ``reset(seed=s * n_envs + i)``, and seeds 0 and 1 share no stream (SB3's ``s + i`` shares
    all but one), also once PPO is built on the envs (``PPO(seed=)`` seeds them again: a review
    found the study's runs trained on SB3's streams)."""
    firsts = {}
    for seed in (0, 1):
        venv = make_training_env({"mode": "residual"}, n_envs=3, seed=seed)
        make_ppo(venv, seed)
        venv.reset()
        for i, env in enumerate(venv.venv.envs):
            firsts[seed, i] = env.unwrapped.episode.tether_force.copy()
    single = gym.make("PegInHole-v3", mode="residual").unwrapped
    for (seed, i), tether in firsts.items():
        single.reset(seed=seed * 3 + i)
        np.testing.assert_array_equal(tether, single.episode.tether_force)
    assert all(not np.array_equal(firsts[0, i], firsts[1, j]) for i in range(3) for j in range(3))


def test_a_training_run_has_16_envs_of_128_steps_and_fused_adam():
    """The rollout is 2048 frames as 16 envs x 128 steps; Adam is SB3's (``eps=1e-5``) as torch's
    fused kernel; the Gaussians' argument checks are off (they cost torch calls every step)."""
    import torch

    assert N_ENVS * PPO_DEFAULTS["n_steps"] == 2048
    venv = make_training_env({"mode": "residual"}, n_envs=N_ENVS, seed=0)
    assert isinstance(venv.venv, FreshInfoDummyVecEnv) and venv.num_envs == 16
    model = make_ppo(venv, seed=0)
    assert model.n_steps * model.n_envs == 2048
    group = model.policy.optimizer.param_groups[0]
    assert isinstance(model.policy.optimizer, torch.optim.Adam)
    assert group["eps"] == 1e-5 and group["fused"] is True and group["lr"] == 3e-4
    torch.distributions.Normal(0.0, -1.0)  # no argument check (it would refuse a negative scale)


def test_a_learned_policys_deterministic_action_is_sb3s_bit_for_bit():
    """``LearnedPolicy`` computes the mean action with the actor alone: for random weights and
    observations (one, or a batch, in float64) it equals
    ``model.predict``'s exactly, clipped to the action space included."""
    import torch

    venv = make_training_env({"mode": "residual"}, n_envs=1, seed=0)
    model = make_ppo(venv, seed=0)
    with torch.no_grad():
        for parameter in model.policy.parameters():
            parameter.normal_(0.0, 0.5)  # large enough that some actions are clipped
    policy = LearnedPolicy(model)
    observations = np.random.default_rng(1).normal(0.0, 3.0, (32, 37))
    batch, _ = policy.predict(observations)
    expected, _ = model.predict(observations, deterministic=True)
    np.testing.assert_array_equal(batch, expected)
    assert np.any(np.abs(expected) == 1.0)  # the clip was exercised
    for observation in observations[:8]:
        single, _ = policy.predict(observation)
        assert single.shape == (6,)
        np.testing.assert_array_equal(single, model.predict(observation, deterministic=True)[0])
    with pytest.raises(ValueError, match=r"observation must have shape \(37,\)"):
        policy.predict(np.zeros(74))
    stochastic, _ = policy.predict(observations, deterministic=False)
    assert not np.array_equal(stochastic, batch)  # sampled by SB3


def test_a_learned_policy_takes_its_fast_path_only_for_the_standard_mlp():
    """Another activation keeps the fast path (and its equality); a layer type or a policy
    method of its own falls back to ``model.predict``; training after the policy was made is
    seen (the actor's tensors are referenced, not copied)."""
    import torch

    venv = make_training_env({"mode": "residual"}, n_envs=1, seed=0)
    observations = np.random.default_rng(2).normal(0.0, 3.0, (16, 37))
    relu = make_ppo(venv, seed=0, net_arch=dict(pi=[32], vf=[32]))
    relu.policy.mlp_extractor.policy_net[1] = torch.nn.ReLU()
    policy = LearnedPolicy(relu)
    with torch.no_grad():
        for parameter in relu.policy.parameters():
            parameter.normal_(0.0, 0.5)  # after the policy was made
    assert policy.fast_path
    np.testing.assert_array_equal(
        policy.predict(observations)[0], relu.predict(observations, deterministic=True)[0]
    )

    class Scaled(torch.nn.Linear):
        def forward(self, x):
            return 2.0 * super().forward(x)

    custom = make_ppo(venv, seed=0)
    custom.policy.action_net = Scaled(64, 6)
    fallback = LearnedPolicy(custom)
    assert not fallback.fast_path
    np.testing.assert_array_equal(
        fallback.predict(observations)[0], custom.predict(observations, deterministic=True)[0]
    )


def _with_sb3_policy(model):
    import torch

    from agents.training_policy import TrainingPolicy, use_sb3_policy

    use_sb3_policy(model)
    assert not isinstance(model.policy, TrainingPolicy)
    return model, torch


def test_the_training_policys_calls_are_sb3s_bit_for_bit():
    """``TrainingPolicy.forward`` (sampled and deterministic) and ``evaluate_actions`` return
    SB3's ``MlpPolicy`` tensors exactly, their gradients included, from the same random state."""
    model, twin = (
        make_ppo(make_training_env({"mode": "residual"}, n_envs=2, seed=0), 0, n_steps=64)
        for _ in range(2)
    )
    twin, torch = _with_sb3_policy(twin)
    for policy in (model.policy, twin.policy):
        with torch.no_grad():
            torch.manual_seed(3)
            for parameter in policy.parameters():
                parameter.normal_(0.0, 0.5)
    observations = torch.as_tensor(
        np.random.default_rng(4).normal(0, 3, (16, 37)), dtype=torch.float32
    )
    actions = torch.as_tensor(np.random.default_rng(5).normal(0, 1, (16, 6)), dtype=torch.float32)
    for deterministic in (False, True):
        with torch.no_grad():
            torch.manual_seed(6)
            ours = model.policy(observations, deterministic=deterministic)
            torch.manual_seed(6)
            theirs = twin.policy(observations, deterministic=deterministic)
        for a, b in zip(ours, theirs, strict=True):
            assert torch.equal(a, b)
    # Sampled with the gradient on: the actions carry it (Normal.rsample), as SB3's do.
    sampled = []
    for policy in (model.policy, twin.policy):
        torch.manual_seed(8)
        drawn, value, log_prob = policy(observations)
        assert drawn.requires_grad
        total = drawn.sum() + value.sum() + log_prob.sum()
        sampled.append(torch.autograd.grad(total, list(policy.parameters())))
    for a, b in zip(*sampled, strict=True):
        assert torch.equal(a, b)
    ours = model.policy.evaluate_actions(observations, actions)
    theirs = twin.policy.evaluate_actions(observations, actions)
    for a, b in zip(ours, theirs, strict=True):
        assert torch.equal(a, b)
    grads = [
        torch.autograd.grad(sum(t.sum() for t in out), list(p.parameters()))
        for out, p in ((ours, model.policy), (theirs, twin.policy))
    ]
    for a, b in zip(*grads, strict=True):
        assert torch.equal(a, b)


def test_training_with_the_training_policy_is_sb3s_training_bit_for_bit():
    """Two rollouts and their updates: the same parameters, to the last bit, as SB3's policy
    (each run made and trained in turn: they share torch's and NumPy's global random state)."""
    runs = []
    for sb3s in (False, True):
        run = make_ppo(
            make_training_env({"mode": "residual"}, n_envs=2, seed=0),
            0,
            n_steps=64,
            batch_size=64,
            n_epochs=2,
        )
        if sb3s:
            run, torch = _with_sb3_policy(run)
        runs.append(run.learn(256))
    model, twin = runs
    assert model.num_timesteps == twin.num_timesteps == 256
    for a, b in zip(model.policy.parameters(), twin.policy.parameters(), strict=True):
        assert torch.equal(a, b)


def test_a_saved_model_loads_as_itself_and_into_sb3s_own_policy(tmp_path):
    """``model.zip`` loads with its ``TrainingPolicy``, and into SB3's ``ActorCriticPolicy``
    (the README's recipe without this package) with the same actions."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.policies import ActorCriticPolicy

    from agents.training_policy import TrainingPolicy

    model = make_ppo(make_training_env({"mode": "residual"}, 1, seed=0), 0, n_steps=64)
    model.learn(64)
    model.save(tmp_path / "model.zip")
    observations = np.random.default_rng(9).normal(0, 2, (8, 37)).astype(np.float32)
    expected, _ = model.predict(observations, deterministic=True)
    ours = PPO.load(tmp_path / "model.zip", device="cpu")
    theirs = PPO.load(
        tmp_path / "model.zip", device="cpu", custom_objects={"policy_class": ActorCriticPolicy}
    )
    assert type(ours.policy) is TrainingPolicy and type(theirs.policy) is ActorCriticPolicy
    for loaded in (ours, theirs):
        np.testing.assert_array_equal(loaded.predict(observations, deterministic=True)[0], expected)


def test_the_training_policy_falls_back_to_sb3_for_other_networks():
    """A replaced module is seen at the next call: a layer type of its own goes through SB3's
    methods (and gives what they give), a plain activation keeps the plain path."""
    import torch

    venv = make_training_env({"mode": "residual"}, n_envs=1, seed=0)
    model = make_ppo(venv, seed=0, n_steps=64, batch_size=64)
    observations = torch.zeros(4, 37)
    model.policy(observations)
    assert model.policy.plain_path

    class Scaled(torch.nn.Linear):
        def forward(self, x):
            return 2.0 * super().forward(x)

    model.policy.value_net = Scaled(64, 1)
    assert not model.policy.plain_path
    values, _, _ = model.policy.evaluate_actions(observations, torch.zeros(4, 6))
    latent = model.policy.mlp_extractor.forward_critic(observations)
    assert torch.equal(values, model.policy.value_net(latent))
    model.policy.value_net = torch.nn.Linear(64, 1)
    model.policy.mlp_extractor.policy_net[1] = torch.nn.ReLU()
    assert model.policy.plain_path
    # A re-assigned parameter is the one used (the layers read them at every call).
    model.policy.action_net.weight = torch.nn.Parameter(torch.zeros(6, 64))
    mean, _, _ = model.policy(observations, deterministic=True)
    assert torch.equal(mean, model.policy.action_net.bias.expand(4, 6))
    # A network that is not a Sequential goes through SB3's methods, as SB3 runs it.
    model.policy.mlp_extractor.policy_net = torch.nn.Linear(37, 64)
    assert not model.policy.plain_path
    assert model.policy(observations)[0].shape == (4, 6)


def test_evaluation_is_on_fixed_episodes_and_reports_everything():
    seeds = evaluation_seeds(5)
    assert seeds == evaluation_seeds(5) and min(seeds) >= 1_000_000
    first, records = evaluate(PureModelPolicy, {"mode": "residual"}, seeds, "pure")
    again, _ = evaluate(PureModelPolicy, {"mode": "residual"}, seeds, "pure")
    assert first == again
    assert first.episodes == 5 and sum(first.outcomes.values()) == 5
    assert first.success_ci_low <= first.success_rate <= first.success_ci_high
    assert all(r.peak_force >= 0 and r.stiffness_error > 0 for r in records)
    assert all(0.0 <= r.final_offset <= r.largest_offset for r in records)
    assert "| pure |" in results_table([first])
    with pytest.raises(ValueError, match="n_episodes"):
        evaluation_seeds(0)


def test_rewards_are_normalised_with_the_runs_own_discount():
    """``VecNormalize`` scales rewards by the discounted return PPO optimises: a run's ``gamma``
    reaches it (a config with another gamma once normalised with 0.98 regardless)."""
    for gamma in (0.9, PPO_DEFAULTS["gamma"]):
        venv = make_training_env({"mode": "residual"}, 1, seed=0)
        model = make_ppo(venv, 0, gamma=gamma)
        assert model.gamma == gamma and model.get_env().gamma == gamma
        venv.reset()
        venv.step(np.zeros((1, 6)))
        np.testing.assert_allclose(venv.returns, venv.get_original_reward())  # one step: r
        reward = venv.get_original_reward()
        venv.step(np.zeros((1, 6)))
        np.testing.assert_allclose(venv.returns, gamma * reward + venv.get_original_reward())
        venv.close()


def test_episode_sets_are_disjoint_and_named():
    """Calibration, evaluation and the fresh check set never share an episode (README, "The
    stiffness map"); an unknown set is refused by name."""
    sets = {name: set(evaluation_seeds(1000, name)) for name in EPISODE_SETS}
    assert set(sets) == {"evaluation", "calibration", "fresh"}
    assert sets["evaluation"] == set(evaluation_seeds(1000))
    for a, b in [("evaluation", "calibration"), ("evaluation", "fresh"), ("calibration", "fresh")]:
        assert not sets[a] & sets[b]
    with pytest.raises(ValueError, match="episode_set.*'tuning'"):
        evaluation_seeds(5, "tuning")
    with pytest.raises(ValueError, match="one set's size"):
        evaluation_seeds(1_000_001, "evaluation")  # would run into the calibration set


def test_wilson_interval():
    low, high = wilson_interval(50, 100)
    assert low == pytest.approx(0.404, abs=1e-3) and high == pytest.approx(0.596, abs=1e-3)
    assert wilson_interval(0, 10)[0] == 0.0 and wilson_interval(10, 10)[1] == 1.0


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["floating_peg", "arm"])
def test_stiffness_map_calibration(robot):
    """The task's four requirements on 100 evaluation episodes (the README's maps have 200, and a
    fresh set of 300), on both robots: the expert near the ceiling; the pure model, the best
    constant (the published CMA-ES one and a dense grid), another episode's schedule and the
    population-mean schedule each clearly below it; soft constants are dragged off by the cable
    (time-out), stiff ones fail on the side load."""
    seeds = evaluation_seeds(100)
    best = constant_entry("best constant (CMA-ES)", np.array(BEST_CONSTANTS[robot]))
    entries = {e.name: e for e in [*reference_entries(), best, *grid_entries()]}
    summaries = {
        s.policy: s
        for s in evaluate_entries(list(entries.values()), seeds, 2, env_overrides={"robot": robot})
    }
    expert = summaries["expert replay K_star"].success_rate
    constants = [s for name, s in summaries.items() if entries[name].kind == "constant"]
    assert expert >= 0.85
    assert summaries["pure model K_hat"].success_rate <= expert - 0.20
    assert max(s.success_rate for s in constants) <= expert - 0.15
    assert summaries["expert replay, another episode's K_star"].success_rate <= expert - 0.10
    assert summaries["expert replay, population-mean K_star"].success_rate <= expert - 0.10
    soft = summaries["isotropic 300"]
    stiff = summaries["isotropic 8000"]
    assert soft.success_rate < 0.1 and soft.outcomes.get("timeout", 0) >= 50
    assert stiff.outcomes.get("side_load", 0) >= 30


def test_constant_search_finds_the_better_of_two_constants(monkeypatch):
    """CMA-ES on a cheap stand-in objective: it must move towards the optimum it is given."""
    from agents import stiffness_choices as module

    target = np.array([np.log(2500.0), np.log(2500.0), np.log(3000.0), 0.0, 0.0, 0.0])
    monkeypatch.setattr(
        module,
        "_success_of_parameters",
        lambda args: float(np.exp(-np.sum((args[0] - target) ** 2))),
    )
    result = module.search_constant(candidates=240, train_episodes=1, workers=1)
    best_score, best = result.candidates[0]
    assert result.evaluated >= 240 and best_score > 0.9
    np.testing.assert_allclose(best[:3], target[:3], atol=0.35)
    assert len(result.best(5)) == 5


def test_each_action_space_commands_the_expert_through_its_inverse(capsys):
    """``scripts/residual_reach.py``'s premise: within its bounds a mode's ``stiffness_to_action``
    of ``K_star`` commands ``K_star`` itself (scratch and the log-Euclidean residual on the
    first steps of an episode, whose correction lies inside the bounds); the script prints one row
    per action space."""
    from scripts import residual_reach

    for kwargs in ({"mode": "scratch"}, residual_reach.LOG_EUCLIDEAN):
        env = gym.make("PegInHole-v3", **kwargs).unwrapped
        env.reset(seed=1_000_000)
        for _ in range(5):
            expert = env.expert_stiffness
            _, _, terminated, _, info = env.step(env.reference_action("expert"))
            np.testing.assert_allclose(info["stiffness"], expert, rtol=1e-6, atol=1e-6)
            assert not terminated
    assert residual_reach.main(["--episodes", "2"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| ")]
    assert len(rows) == 1 + len(residual_reach.ACTION_SPACES)
    assert residual_reach.main(["--episodes", "0"]) == 2
    assert residual_reach.main(["--episodes", "1", "--bounds", "--sources"]) == 0
    assert "percentile" in capsys.readouterr().out


def test_the_reach_scripts_replayed_bases_are_the_envs_bases(capsys):
    """``residual_reach.py --shapes`` replays the same schedules the env's ``"flattened"`` and
    ``"recentred"`` sources give the residual as its base, and prints one row per schedule for
    each episode set."""
    from scripts import residual_reach

    constant = np.array(BEST_CONSTANTS["floating_peg"])
    scratch = gym.make("PegInHoleScratch-v3").unwrapped
    scratch.reset(seed=4)
    for source, kwargs, schedule in (
        ("flattened", {}, residual_reach.human_schedule("own", flatten=True)),
        (
            "recentred",
            {"constant_stiffness": constant},
            residual_reach.human_schedule("own", constant),
        ),
    ):
        base = gym.make("PegInHole-v3", stiffness_source=source, **kwargs).unwrapped
        base.reset(seed=4)
        expected = [base.prior_schedule.matrix(k) for k in range(base.n_steps + 1)]
        np.testing.assert_allclose(schedule(scratch), expected, rtol=1e-9)
    own_level = residual_reach.human_schedule("mean", "own")(scratch)  # the own prior's level
    own = np.array([scratch.prior_schedule.matrix(k) for k in range(scratch.n_steps + 1)])
    np.testing.assert_allclose(
        spd_log(own_level).mean(axis=0), spd_log(own).mean(axis=0), atol=1e-9
    )
    assert residual_reach.main(["--episodes", "2", "--shapes", "--no-reach"]) == 0
    out = capsys.readouterr().out
    assert "| 2 evaluation episodes | 2 fresh episodes |" in out
    rows = [line for line in out.splitlines() if line.startswith("| ") and "%" in line]
    assert len(rows) == len(residual_reach.SHAPE_ROWS)
    differences = [line for line in out.splitlines() if " - " in line and line.startswith("| ")]
    assert len(differences) == len(residual_reach.SHAPE_DIFFERENCES)
    assert "K_star commanded" not in out  # --no-reach
    assert residual_reach.main(["--shapes", "--level-scale", "0"]) == 2


def test_the_reach_script_runs_on_a_task_version(capsys):
    """``residual_reach.py --version v4`` builds every env on v4's task and each robot's v4 best
    constant (not v3's), and says which task it ran."""
    from scripts import residual_reach
    from train.stored import best_constant

    on_best = next(k for k in residual_reach.ACTION_SPACES.values() if "constant_stiffness" in k)
    kwargs = residual_reach.on_task(on_best, "arm", "v4")
    assert kwargs["task"] == VERSIONS["v4"] and kwargs["robot"] == "arm"
    assert kwargs["constant_stiffness"] == best_constant("arm", "v4") != best_constant("arm")
    assert residual_reach.on_task({"mode": "scratch"}, "arm", "v3")["task"] == VERSIONS["v3"]
    assert residual_reach.main(["--episodes", "1", "--version", "v4", "--robot", "arm"]) == 0
    assert "K_star commanded in each action space, arm v4, 1 evaluation episodes" in (
        capsys.readouterr().out
    )


def test_paired_differences_are_the_mean_over_the_same_episodes():
    from scripts.residual_reach import paired_difference_cell

    first, second = np.array([1.0, 1, 0, 0]), np.array([0.0, 1, 0, 0])
    assert paired_difference_cell(first, second).startswith("+25.0 (+0.0 to +")
    assert paired_difference_cell(second, first).startswith("-25.0 (-")
    assert paired_difference_cell(first, first) == "+0.0 (+0.0 to +0.0)"
    many = np.tile([1.0, 0.0], 200)  # every episode differs: a tight interval around +50
    cell = paired_difference_cell(many, np.zeros(400))
    low, high = (float(x) for x in cell[cell.index("(") + 1 : -1].split(" to "))
    assert cell.startswith("+50.0") and 44 < low < 50 < high < 56
