"""The policy PPO trains: SB3's ``MlpPolicy`` with its two hot calls written out.

A run calls the policy once per rollout step (``forward``, on 16 observations: about 19,000 calls
in 300k frames) and once per minibatch (``evaluate_actions``, on 256: about 12,000). Through SB3's
modules and distribution objects a call costs more Python than arithmetic; here both are the same
torch operations on the same tensors in the same order as SB3's (``agents.mlp_layers``, the
diagonal Gaussian's ``log_prob`` and ``entropy`` as ``torch.distributions.Normal`` computes them),
so actions, values, log-probabilities, entropies and gradients equal SB3's bit for bit (tested)
and the random stream is drawn the same way. Any policy that is not exactly SB3's standard MLP
with a state-independent diagonal Gaussian goes through SB3's own methods.
"""

from __future__ import annotations

import math

import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.policies import ActorCriticPolicy

from agents.mlp_layers import MlpLayers, flatten, run, standard_mlp_layers

_LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))
_ENTROPY_CONSTANT = 0.5 + 0.5 * math.log(2 * math.pi)


class TrainingPolicy(ActorCriticPolicy):
    """``MlpPolicy`` (the same networks, initialisation, optimiser and saved parameters) whose
    ``forward`` and ``evaluate_actions`` skip the modules' call machinery. The plain layers read
    each layer's current parameters at every call (a replaced or re-assigned parameter is seen)
    and are re-made when a module is replaced."""

    _plain_cache: tuple | None = None

    def _plain_layers(self) -> MlpLayers | None:
        """The networks as plain functions, re-made whenever a module was replaced (a cheap
        identity check per call), ``None`` for anything but the standard MLP and Gaussian."""
        networks = self.mlp_extractor
        nets = (networks.policy_net, networks.value_net)
        if not all(type(net) is torch.nn.Sequential for net in nets):
            return None  # SB3 runs any module there; the plain path only Sequential's layers
        structure = (
            self.pi_features_extractor,
            networks,
            *nets[0],
            *nets[1],
            self.action_net,
            self.value_net,
            self.action_dist,
        )
        cached = self._plain_cache
        if cached is None or cached[0] != structure:
            standard = (
                isinstance(self.action_dist, DiagGaussianDistribution)
                and self.share_features_extractor
                and not self.squash_output
            )
            cached = (structure, standard_mlp_layers(self) if standard else None)
            self._plain_cache = cached
        return cached[1]

    def _mean_std_value(self, layers: MlpLayers, obs: torch.Tensor):
        features = flatten(obs.float())  # preprocess_obs of a Box, then FlattenExtractor
        mean = run(layers.actor, features)
        value = run(layers.critic, features)
        std = torch.ones_like(mean) * self.log_std.exp()  # DiagGaussianDistribution's
        return mean, std, value

    def forward(self, obs: torch.Tensor, deterministic: bool = False):
        layers = self._plain_layers()
        if layers is None:
            return super().forward(obs, deterministic)
        mean, std, value = self._mean_std_value(layers, obs)
        if deterministic:
            actions = mean
        else:  # Normal.rsample, as SB3's DiagGaussianDistribution.sample
            actions = mean + torch.empty_like(mean).normal_() * std
        log_prob = _log_prob(actions, mean, std)
        return actions.reshape((-1, *self.action_space.shape)), value, log_prob

    def evaluate_actions(self, obs: torch.Tensor, actions: torch.Tensor):
        layers = self._plain_layers()
        if layers is None:
            return super().evaluate_actions(obs, actions)
        mean, std, value = self._mean_std_value(layers, obs)
        entropy = (_ENTROPY_CONSTANT + torch.log(std)).sum(dim=1)
        return value, _log_prob(actions, mean, std), entropy

    @property
    def plain_path(self) -> bool:
        """Whether the next call runs the plain layers, not SB3's modules, for tests to check."""
        return self._plain_layers() is not None


def _log_prob(actions: torch.Tensor, mean: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
    """``Normal(mean, std).log_prob(actions)`` summed over the action's components."""
    var = std**2
    return (-((actions - mean) ** 2) / (2 * var) - std.log() - _LOG_SQRT_2PI).sum(dim=1)


def use_sb3_policy(model: BaseAlgorithm) -> None:
    """Put SB3's own ``MlpPolicy`` with the same parameters (and a fresh optimiser of the same
    settings) in place of ``model``'s policy, leaving torch's random state as it was: the
    comparison the tests and ``benchmarks/ppo_speed.py --ablate`` make."""
    random_state = torch.get_rng_state()  # building a policy draws its initial weights
    policy = ActorCriticPolicy(
        model.observation_space, model.action_space, model.lr_schedule, **model.policy_kwargs
    )
    torch.set_rng_state(random_state)
    policy.load_state_dict(model.policy.state_dict())
    model.policy = policy.to(model.device)
