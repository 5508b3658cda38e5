"""What a learner of the study is (``Learner``: one record holds all of it) and the questions it
is compared in (``Pair``); the study's learners are ``train.learners``' records."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

from train.stored import BEST_CONSTANT

THE_BEST_CONSTANT = "the best constant"
"""An env option's value in a learner's record that stands for the best constant of the study's
robot and task version (``Learner.env_kwargs`` puts it in): a learner that builds on the best
constant is one record for every map."""

STIFFNESS_KWARGS = ("origin_stiffness", "constant_stiffness")
"""The env kwargs that can hold ``THE_BEST_CONSTANT``."""


def with_the_best_constant(
    kwargs: dict[str, Any], best_constant: Sequence[Sequence[float]]
) -> dict[str, Any]:
    """``kwargs`` with each ``THE_BEST_CONSTANT`` made ``best_constant``."""
    return kwargs | {
        name: best_constant for name in STIFFNESS_KWARGS if kwargs.get(name) == THE_BEST_CONSTANT
    }


GROUPS = ("main", "control", "extra", "variant")
"""A learner's group: the study's modes, its controls, its experiments (``--seeds-extra`` seeds)
and the variants it does not run by default (the tuning's and ``--learners``')."""


class Pair(NamedTuple):
    """A question the study asks of two learners: ``P(first > second)``, the probability of
    improvement of ``first`` over ``second`` at the end (``on_curve``: also on the learning curve,
    at ``train.analysis.CURVE_PAIR_STEPS``)."""

    first: str
    second: str
    question: str
    on_curve: bool = False

    @property
    def key(self) -> str:
        """The pair's name in the report, ``"first > second"``."""
        return f"{self.first} > {self.second}"


@dataclass(frozen=True)
class Learner:
    """One learner of the study, all it is in one record: a PPO set-up (an action mode, env
    options and PPO options), the question it answers, its group, its colour in the figures, the
    pairs it is compared in (each listed once, on the later of its two learners) and its tuning
    (``tuned``: ``train/tune.py`` tunes it by default; ``tuned_as``: the learner whose tuned
    setting it runs at, a control's partner)."""

    name: str
    mode: str
    colour: str
    group: str
    env: tuple = ()  # (key, value) pairs for the env
    ppo: tuple = ()  # (key, value) pairs for agents.ppo.ppo_settings
    role: str = ""
    pairs: tuple[str, ...] = ()  # "first > second: question", each pair on its later learner
    on_curve: tuple[str, ...] = ()  # the pairs ("first > second") read on the curve too
    tuned: bool = False  # train/tune.py tunes it by default
    tuned_as: str = ""  # the learner whose tuned setting this one runs at (a control's partner)

    def __post_init__(self) -> None:
        if self.group not in GROUPS:
            raise ValueError(f"{self.name}: group must be one of {GROUPS}, got {self.group!r}")
        if self.tuned and self.tuned_as:
            raise ValueError(f"{self.name}: tuned itself or as {self.tuned_as}, not both")
        keys = [pair.key for pair in self.comparisons]
        for pair in self.comparisons:
            if self.name not in (pair.first, pair.second):
                raise ValueError(f"{self.name}: its pair {pair.key!r} does not compare it")
        if set(self.on_curve) - set(keys):
            raise ValueError(f"{self.name}: on_curve {self.on_curve} must be among {keys}")

    @property
    def comparisons(self) -> tuple[Pair, ...]:
        """The record's pairs as :class:`Pair` s."""
        pairs = []
        for text in self.pairs:
            names, _, question = text.partition(": ")
            first, _, second = names.partition(" > ")
            pairs.append(Pair(first, second, question, names in self.on_curve))
        return tuple(pairs)

    @property
    def builds_on_the_best_constant(self) -> bool:
        return THE_BEST_CONSTANT in dict(self.env).values()

    def env_kwargs(
        self, best_constant: Sequence[Sequence[float]] = BEST_CONSTANT
    ) -> dict[str, Any]:
        """The env's kwargs, ``THE_BEST_CONSTANT`` made ``best_constant`` (by default the floating
        peg's on v3, the study's first map)."""
        kwargs = with_the_best_constant({"mode": self.mode} | dict(self.env), best_constant)
        for name in STIFFNESS_KWARGS:  # 3x3s, as JSON lists
            if name in kwargs:
                kwargs[name] = [list(row) for row in kwargs[name]]
        return kwargs
