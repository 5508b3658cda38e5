"""Robots: one class and one MJCF file each (``envs/assets/robots/``)."""

from envs.robots.arm import Arm
from envs.robots.base import Robot
from envs.robots.floating_peg import FloatingPeg

ROBOTS: dict[str, type[Robot]] = {FloatingPeg.name: FloatingPeg, Arm.name: Arm}

__all__ = ["ROBOTS", "Arm", "FloatingPeg", "Robot"]
