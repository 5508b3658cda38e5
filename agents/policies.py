"""Policies with SB3's ``predict`` interface, so evaluation code treats them all like a PPO model.

The non-learned ones command a stiffness and let the env translate it into its action space
(``PegInHoleEnv.reference_action``): the pure model (``K_hat``, in residual mode simply ``a = 0``),
expert replay (``K_star``, privileged: the demonstrator's real stiffness) and constant stiffness.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from agents.mlp_layers import flatten, run, standard_mlp_layers
from envs.observation import AXIAL_FORCE, PHASE


class StiffnessPolicy:
    """Base of the non-learned policies: ``predict`` asks each env for the action that commands
    this policy's stiffness at its current step."""

    kind: str = ""

    def __init__(self, env: Any):
        self.env = env

    def stiffness_argument(self) -> np.ndarray | None:
        return None

    def _actions(self) -> np.ndarray:
        argument = self.stiffness_argument()
        if isinstance(self.env, VecEnv):
            return np.stack(self.env.env_method("reference_action", self.kind, argument))
        return self.env.unwrapped.reference_action(self.kind, argument)

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        return self._actions(), state


class PureModelPolicy(StiffnessPolicy):
    """The human model's prior ``K_hat(t)`` as it is: zero residual."""

    kind = "prior"


class ExpertReplayPolicy(StiffnessPolicy):
    """Replays ``K_star(t)``, the stiffness the skilled demonstrator really used."""

    kind = "expert"


class ConstantStiffnessPolicy(StiffnessPolicy):
    """One fixed task-frame stiffness ``K`` (N/m) for the whole episode."""

    kind = "constant"

    def __init__(self, env: Any, stiffness: np.ndarray):
        super().__init__(env)
        stiffness = np.asarray(stiffness, dtype=float)
        if stiffness.shape != (3, 3) or not np.all(np.isfinite(stiffness)):
            raise ValueError(f"stiffness must be a finite 3x3 matrix, got shape {stiffness.shape}")
        if np.linalg.eigvalsh(0.5 * (stiffness + stiffness.T)).min() <= 0:
            raise ValueError("stiffness must be symmetric positive definite")
        self.stiffness = stiffness

    def stiffness_argument(self) -> np.ndarray:
        return self.stiffness


class ScheduleReplayPolicy(StiffnessPolicy):
    """Replays a stiffness schedule built from each episode: ``schedule(env)`` gives it at every
    control step, ``(n_steps + 1, 3, 3)`` N/m, once per episode (non-learned rows made of the
    episode's schedules, such as the human time course on another level). One env, not a
    ``VecEnv``."""

    kind = "constant"

    def __init__(self, env: Any, schedule: Any):
        if isinstance(env, VecEnv):
            raise ValueError("ScheduleReplayPolicy replays one env's episodes, not a VecEnv's")
        super().__init__(env)
        self.schedule = schedule
        self._episode, self._stiffness = None, None

    def stiffness_argument(self) -> np.ndarray:
        env = self.env.unwrapped
        if env.episode is not self._episode:
            self._episode, self._stiffness = env.episode, np.asarray(self.schedule(env))
        return self._stiffness[env.control_step]


class LearnedPolicy:
    """A trained SB3 model with the observation normalisation it was trained with.

    The deterministic action of an actor-critic policy with a Box action space (PPO's) is its
    Gaussian's mean, clipped to the space: for SB3's standard MLP policy on flat, non-image
    observations it is computed here from the actor's own tensors (the same torch calls SB3's
    ``predict`` makes for it, bit for bit: a test compares them) without the value head, the
    distribution object, the modules' call machinery and the per-call set-up, which cost more
    than the network itself (evaluation calls it one observation at a time: 64-80 us a call here
    against 115-136 us through the modules, README "Speed"; ``agents.mlp_layers``). The actor's
    parameters are read at every call, so a policy made before more training acts with the new
    weights. Any other architecture (a custom extractor, extractor network, layer
    or policy method), other models, and stochastic actions go through ``model.predict``."""

    def __init__(self, model: BaseAlgorithm, normalizer: VecNormalize | None = None):
        self.model = model
        self.normalizer = normalizer
        policy = model.policy
        self._layers = None
        if (
            isinstance(policy, ActorCriticPolicy)
            and isinstance(model.action_space, spaces.Box)
            and not policy.squash_output
        ):
            policy.set_training_mode(False)  # as predict() does at every call
            layers = standard_mlp_layers(policy)
            self._layers = None if layers is None else layers.actor
            self._low = model.action_space.low
            self._high = model.action_space.high

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        if self.normalizer is not None:
            observation = self.normalizer.normalize_obs(observation)
        if deterministic and self._layers is not None:
            return self._mean_action(np.asarray(observation)), state
        return self.model.predict(observation, state, episode_start, deterministic)

    def _mean_action(self, observation: np.ndarray) -> np.ndarray:
        shape = self.model.policy.observation_space.shape
        if observation.shape[-len(shape) :] != shape or observation.ndim > len(shape) + 1:
            raise ValueError(
                f"observation must have shape {shape} or (n, {', '.join(map(str, shape))}), "
                f"got {observation.shape}"
            )
        with torch.inference_mode():
            hidden = torch.as_tensor(observation, dtype=torch.float32).reshape(-1, *shape)
            hidden = run(self._layers, flatten(hidden))
        # np.clip's NaN and bounds behaviour without its wrapper's per-call cost
        action = np.minimum(np.maximum(hidden.numpy(), self._low), self._high)
        action = action.reshape(-1, *self.model.action_space.shape)
        return action if observation.ndim > len(shape) else action[0]

    @property
    def fast_path(self) -> bool:
        """Whether deterministic actions skip ``model.predict`` (the standard MLP), for tests."""
        return self._layers is not None


SWITCH_STIFF = np.diag([8000.0, 8000.0, 3000.0])  # N/m: holds the peg against the cable
SWITCH_COMPLIANT = np.diag([400.0, 400.0, 3000.0])  # N/m: the part guides it, the press holds it


class ForceTriggeredSwitchPolicy(StiffnessPolicy):
    """A control engineer's two-phase schedule without a demonstration: ``stiff`` until the wrist
    sensor feels the part (the observation's ``AXIAL_FORCE`` above ``threshold`` N), then
    ``compliant`` for the rest of the episode (latched). From the observation alone."""

    kind = "constant"

    def __init__(
        self,
        env: Any,
        stiff: np.ndarray = SWITCH_STIFF,
        compliant: np.ndarray = SWITCH_COMPLIANT,
        threshold: float = 1.5,
    ):
        super().__init__(env)
        self.stiff, self.compliant = np.asarray(stiff, float), np.asarray(compliant, float)
        self.threshold = float(threshold)
        self._touched: np.ndarray | None = None

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        observation = np.atleast_2d(observation)
        if self._touched is None or len(self._touched) != len(observation):
            self._touched = np.zeros(len(observation), dtype=bool)
        # A new episode starts at step 0 (its phase is zero).
        self._touched &= observation[:, PHASE] > 0.0
        self._touched |= np.abs(observation[:, AXIAL_FORCE]) > self.threshold
        targets = [self.compliant if touched else self.stiff for touched in self._touched]
        if isinstance(self.env, VecEnv):
            actions = [
                self.env.env_method("reference_action", "constant", K, indices=[i])[0]
                for i, K in enumerate(targets)
            ]
            return np.stack(actions), state
        return self.env.unwrapped.reference_action("constant", targets[0]), state
