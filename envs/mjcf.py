"""The MJCF files: an env's model composed from them (``compose``: the scene, a robot and a task),
and the values they hold, read without compiling a model (so that Python never restates a
geometry or a timestep the model defines)."""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree
from collections.abc import Callable
from functools import cache
from pathlib import Path

import mujoco
import numpy as np

ASSETS = Path(__file__).parent / "assets"
PRECISION = 9  # decimals kept of derived lengths (nm): the MJCF's own digits, without round-off


@cache
def _tree(relative_path: str) -> ElementTree.Element:
    return ElementTree.parse(ASSETS / relative_path).getroot()


def element(relative_path: str, tag: str, name: str | None = None) -> ElementTree.Element:
    """The first ``<tag>`` (named ``name``, when given) of ``ASSETS / relative_path``."""
    for node in _tree(relative_path).iter(tag):
        if name is None or node.get("name") == name:
            return node
    raise ValueError(f"{relative_path} has no <{tag}>" + (f" named {name!r}" if name else ""))


def numbers(relative_path: str, tag: str, name: str | None, attribute: str) -> np.ndarray:
    """An attribute's numbers: ``numbers("tasks/peg_in_hole.xml", "geom", "wall_px", "size")``."""
    node = element(relative_path, tag, name)
    if node.get(attribute) is None:
        raise ValueError(f"{relative_path}: <{tag} name={name!r}> has no {attribute!r}")
    return np.array([float(value) for value in node.get(attribute).split()])


def length(value: float) -> float:
    """A length derived from MJCF values, rounded to ``PRECISION`` decimals."""
    return round(float(value), PRECISION)


def compose(
    task: str,
    robot: str,
    assets: Path = ASSETS,
    edit: Callable[[mujoco.MjSpec], None] | None = None,
) -> mujoco.MjModel:
    """The model of ``task`` (``tasks/<task>.xml``) with ``robot`` (``robots/<robot>.xml``) in the
    shared scene (``scene.xml``), included in that order: no file per robot and task. ``edit``
    (a task version's change, ``Task.model_edit``) edits the composed ``MjSpec`` before it is
    compiled; without one the MJCF is compiled as it is."""
    for part in (f"robots/{robot}.xml", f"tasks/{task}.xml"):
        if not (assets / part).is_file():
            raise ValueError(f"no MJCF {part} in {assets}")
    xml = (
        f'<mujoco model="{task}_{robot}">'
        '<include file="scene.xml"/>'
        f'<include file="robots/{robot}.xml"/>'
        f'<include file="tasks/{task}.xml"/>'
        "</mujoco>"
    )
    files = {
        path.relative_to(assets).as_posix(): path.read_bytes() for path in assets.rglob("*.xml")
    }
    if edit is None:
        return mujoco.MjModel.from_xml_string(xml, files)
    spec = mujoco.MjSpec.from_string(xml, include=files)
    edit(spec)
    return spec.compile()
