"""SB3's standard MLP actor-critic as plain functions on its own tensors.

For 64-unit networks the modules' call machinery and the distribution objects cost more than the
arithmetic, so the policy calls a run makes most often (evaluation's deterministic action,
:class:`agents.policies.LearnedPolicy`; the rollout's and the minibatch's calls,
:class:`agents.training_policy.TrainingPolicy`) run these instead: the same torch calls on the same
tensors, in the same order, so the same results bit for bit. Each layer reads its module's
parameters at every call, so the layers always compute with the current weights.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import torch
from gymnasium import spaces
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.preprocessing import is_image_space
from stable_baselines3.common.torch_layers import FlattenExtractor, MlpExtractor
from torch.nn import functional

Layer = Callable[[torch.Tensor], torch.Tensor]

_PLAIN_ACTIVATIONS = {torch.nn.Tanh: torch.tanh, torch.nn.ReLU: torch.relu}

_STANDARD_METHODS = (
    "extract_features",
    "get_distribution",
    "_get_action_dist_from_latent",
    "_predict",
)


class MlpLayers(NamedTuple):
    """Both networks after the (flatten) feature extractor: the actor ends in the action layer
    (the Gaussian's mean), the critic in the value layer."""

    actor: list[Layer]
    critic: list[Layer]


def flatten(observation: torch.Tensor) -> torch.Tensor:
    """``FlattenExtractor``'s forward."""
    return torch.flatten(observation, start_dim=1)


def standard_mlp_layers(policy: ActorCriticPolicy) -> MlpLayers | None:
    """The networks of SB3's standard MLP policy as plain functions (``Linear`` layers and Tanh or
    ReLU activations). ``None`` wherever the policy is not exactly that (a subclass overriding how
    features, latents or the distribution are computed, another extractor or extractor network,
    another layer type, image observations, which SB3 rescales), so that callers fall back to
    SB3's own methods."""
    standard_methods = all(
        getattr(type(policy), name) is getattr(ActorCriticPolicy, name)
        for name in _STANDARD_METHODS
    )
    extractor, networks = policy.pi_features_extractor, policy.mlp_extractor
    if not (
        standard_methods
        and type(extractor) is FlattenExtractor
        and type(networks) is MlpExtractor
        and isinstance(policy.observation_space, spaces.Box)
        and not is_image_space(policy.observation_space, check_channels=False)
    ):
        return None
    actor = _plain([*networks.policy_net, policy.action_net])
    critic = _plain([*networks.value_net, policy.value_net])
    return None if actor is None or critic is None else MlpLayers(actor, critic)


class _Linear:
    """``Linear.forward`` without the module's call machinery; the parameters are read at every
    call, so a re-assigned parameter (``load_state_dict(assign=True)``) is the one used."""

    def __init__(self, module: torch.nn.Linear):
        self.module = module

    def __call__(self, hidden: torch.Tensor) -> torch.Tensor:
        module = self.module
        return functional.linear(hidden, module.weight, module.bias)


def _plain(modules: list[torch.nn.Module]) -> list[Layer] | None:
    layers: list[Layer] = []
    for module in modules:
        if type(module) is torch.nn.Linear:
            layers.append(_Linear(module))
        elif type(module) in _PLAIN_ACTIVATIONS:
            layers.append(_PLAIN_ACTIVATIONS[type(module)])
        else:
            return None
    return layers


def run(layers: list[Layer], hidden: torch.Tensor) -> torch.Tensor:
    for layer in layers:
        hidden = layer(hidden)
    return hidden
