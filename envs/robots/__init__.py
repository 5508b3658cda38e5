"""Robots: one class and one MJCF file each (``envs/assets/robots/``)."""

from envs.robots.base import Robot
from envs.robots.floating_peg import FloatingPeg

ROBOTS: dict[str, type[Robot]] = {FloatingPeg.name: FloatingPeg}

__all__ = ["ROBOTS", "FloatingPeg", "Robot"]
