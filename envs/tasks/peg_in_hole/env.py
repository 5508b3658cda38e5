"""Peg-in-hole under Cartesian impedance control with a human stiffness prior: the task's env. What
is not the task (the robot, the impedance, the action mode, the schedules) is ``ImpedanceEnv``'s
(``envs.impedance_env``); the task's config, episodes and rules are this folder's other modules
(``config``, ``episodes``, ``task``)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np
from gymnasium.utils import EzPickle

from envs import kernels
from envs.config import FLAT_PATHS, EnvConfig
from envs.impedance_env import ImpedanceEnv
from envs.observation import observation_size, observation_structure
from envs.rewards import log_distance, reward_terms
from envs.tasks.peg_in_hole.config import TaskConfig
from envs.tasks.peg_in_hole.stall import StallCheck
from envs.tasks.peg_in_hole.task import PegInHoleTask

DEFAULT = EnvConfig(task=TaskConfig())
"""The env's tree at every default (``PegInHoleEnv.default_config``; its flat kwargs read theirs
here)."""


class PegInHoleEnv(ImpedanceEnv):
    r"""
    ## Description
    A square peg (20 x 20 mm, bottom edges rounded 1.5 mm) held by a Cartesian impedance
    controller is inserted 20 mm into a hole with a rounded 3 mm entry, while a cable pulls it
    sideways. In v3 the part is frictionless; in v4 it has Coulomb friction, its coefficient drawn
    per episode from 0.1-0.6 (lubricated to dry steel), ``info["friction_coefficient"]``.
    The reference path and the prior stiffness come from an operator's teleimpedance demonstration
    on this very part (``human_prior.strategy``): the arm endpoint stiffness model of Wu et al.
    turns the operator's posture and EMG into ``K_hat(t)``, the operator's true stiffness is
    ``K_star(t)``. The part has since been re-fixtured: the hole is 1.2-2.0 mm from where the
    demonstration says. The task wants opposite stiffness in turn: stiff across the cable's pull
    while the peg travels (or the pull drags it off the entry), compliant across the hole once it is
    in the entry (or the registration error presses it into the wall past the side-load limit), and
    pressing along the hole (the entry holds the peg against the cable only when it is pressed in).
    MuJoCo evaluates ``F = K (x_ref - x) + D (xdot_ref - xdot)`` at every physics step through three
    actuators along ``K``'s principal axes, with ``D`` critically damped for the effective mass
    along each axis; gravity is compensated; rotational impedance is a fixed wrist spring. SI units
    throughout.

    ## Action Space
    ``Box(-1, 1)``; out-of-range actions are clipped, NaN or infinite actions raise ``ValueError``.
    With eigenvalues ``lambda`` and task-frame axes ``V``, ``K = V diag(lambda) V^T``:

    | mode | shape | meaning |
    |------|-------|---------|
    | ``residual`` | (6,) | ``log K = F (F^T log K_hat F + S(a)) F^T``: a symmetric correction ``S`` of the prior's matrix logarithm, diagonal ``b_d a[:3]``, couplings ``b_o a[3:6]``, in the frame ``F`` (``residual_frame``: the prior's axes or the task frame); with ``residual_parameterization="eigen"`` (v2's residual), ``lambda_i = lambda_hat_i exp(beta a_i)`` along the prior's axes, which turn by the rotation vector ``max_rotation * a[3:6]`` (shape (3,) with ``residual_rotation=False``); ``a = 0`` is exactly the pure model |
    | ``prior`` | (6,) | as ``scratch``; the prior is observed and a penalty pulls ``K`` towards it |
    | ``scratch`` | (6,) | ``log lambda = log lambda_0 + s a[:3]`` (clipped to ``stiffness_range``, ``s`` half its log-span); ``V = R((pi/2) a[3:6]) V_0``; ``a = 0`` is ``origin_stiffness`` (default isotropic at the range's geometric mean) |
    | ``diagonal`` | (3,) | task-frame diagonal gains, log scale over ``stiffness_range`` (robosuite's ``variable_kp``) |

    ## Observation Space
    ``Box(-inf, inf, float64)``, SI units, always finite:

    | index | observation | unit |
    |-------|-------------|------|
    | 0-2 | peg tip relative to the hole as demonstrated (the registration error is unknown) | m |
    | 3-5 | peg tip velocity | m/s |
    | 6-8 | tool rotation from upright (wrist angles) | rad |
    | 9-14 | wrist force/torque sensor, tared at reset (the cable's pull included) | N, N m |
    | 15-17 | reference minus peg tip | m |
    | 18 | phase ``t / T`` | - |
    | 19-24 | ``log K`` in use (upper triangle, K in N/m) | - |
    | 25-27 | prior's log-eigenvalues (``residual``, ``prior`` only) | - |
    | 28-36 | prior's axes, column-major, signs canonical (``residual``, ``prior`` only) | - |

    ## Rewards
    ``reward = reward_progress + reward_success + reward_force + reward_failure + reward_prior``,
    each term in ``info``:
    - ``reward_progress``: ``progress_weight`` x increase of insertion depth / ``success_depth``;
    - ``reward_success``: ``success_bonus`` on the step the peg reaches ``success_depth``;
    - ``reward_force``: ``-force_weight`` x min(peak contact force over the step / force limit,
      2)^2;
    - ``reward_failure``: ``-failure_penalty`` when a force limit is exceeded;
    - ``reward_prior``: ``-prior_weight`` x ``||log K - log K_hat||_F`` (``prior`` mode only).

    ## Starting State
    The peg at rest at the start of the demonstrated path, 45 mm above the nominal top face. Per
    episode (``reset(seed=...)`` makes it reproducible, and the draws do not depend on the mode):
    the part's height, registration error and tilt, clearance, the cable's pull, the robot's joint
    friction, and the operator with their demonstration. Episode ``k`` after ``reset(seed=s)`` is
    the ``k``-th drawn from ``default_rng(s)``, from the stream's copy of ``np_random`` (the env's
    generator then moves to an independent stream: its draws are not the episodes'), up to
    ``EPISODES_PER_DRAW`` (16) at a time with their demonstrations computed together
    (``envs.episode_stream``). Only ``reset(seed=...)`` or assigning ``np_random`` starts a
    new stream; restoring ``np_random``'s state in place does not replay episodes.

    ## Episode End
    Decided by the physics state alone, at every physics step, identically in every mode:
    - success (terminated, ``info["is_success"]``): the peg tip ``success_depth`` inside the hole;
    - failure (terminated, ``info["failure"]`` is ``"force"`` or ``"side_load"``): the net contact
      force on the peg above ``force_limit``, or its part across the hole's axis (side load,
      ``info["lateral_force"]``) above ``lateral_force_limit``;
    - v4 only, failure ``"normal_force"``: the contacts' summed normal force
      (``info["normal_force"]``, what squeezes the part; a wedge's opposite forces cancel in the
      net force) above ``normal_force_limit`` (60 N);
    - v4 only, failure ``"stall"`` (checked at every control step): less than ``stall_progress`` (0.1 mm) of depth over
      ``stall_seconds`` (0.5 s: 10 control steps) that each end pushing against the part's
      friction with the peg held (the reference 1 mm deeper than the tip, summed normal force above
      1 N, friction above 0.8 ``mu N``: ``info["friction_use"]``, the tip slower than 5 mm/s): a
      jam or a peg held on the entry;
    - truncation: the time limit ``TaskConfig.episode_seconds`` (this env owns it; the registered
      ids add no ``TimeLimit``), or a physics blow-up (``info["physics_unstable"]``).

    ## Version History
    - v4: Coulomb friction between the peg and the part (explicit contact pairs, MuJoCo's no-slip
      pass; ``envs.tasks.peg_in_hole.contact``), the summed-normal-force limit and the stall
      (``docs/friction.md``). Not yet recalibrated or tuned: ``PegInHole-v3`` stays the default.
    - v3: the residual is the log-Euclidean correction of ``log K_hat`` (v2's eigenvalue factors
      and rotation could not reach the expert's stiffness: ``residual_parameterization="eigen"``).
    - v2: the task recalibrated on calibration episodes of its own (rounded peg edges, a push that
      leans 0.12-0.22 rad, a per-robot teleimpedance gain, the arm's softer tool mount).
    - v1: the cable, the registration error and the operator's switch (a constant solved v0).
    - v0: first version.

    ## Arguments
    | argument | default | description |
    |----------|---------|-------------|
    | ``mode`` | ``"residual"`` | one of ``residual``, ``prior``, ``scratch``, ``diagonal`` |
    | ``robot`` | ``"floating_peg"`` | the robot (``envs.robots.ROBOTS``) |
    | ``residual_parameterization`` | ``"log_euclidean"`` | ``residual`` mode: ``log_euclidean`` (above) or ``eigen`` (v2's factors and rotation) |
    | ``residual_frame`` | ``"prior"`` | ``log_euclidean``'s frame ``F``: the prior's axes or the task frame (``"task"``) |
    | ``residual_bounds`` | ``(1.7, 1.2)`` | ``log_euclidean``'s ``(b_d, b_o)``, log-units (the correction's 99th percentiles on calibration episodes) |
    | ``residual_rotation`` | ``True`` | ``eigen`` residual: may turn the prior's axes |
    | ``beta`` | ``1.0`` | ``eigen`` residual: eigenvalue factors in ``[e^-beta, e^beta]`` |
    | ``max_rotation`` | ``0.6`` | ``eigen`` residual: rad, axis rotation bound per component |
    | ``stiffness_range`` | ``(30, 8000)`` | N/m, eigenvalue range of ``scratch``/``prior``/``diagonal`` |
    | ``origin_stiffness`` | ``None`` | N/m (3x3), what ``a = 0`` commands in ``scratch``/``prior`` |
    | ``stiffness_source`` | ``"own"`` | the episode's own ``K_hat``/``K_star`` schedules, another episode's (``"shuffled"``), the population mean (``"mean"``), ``constant_stiffness`` at every step (``"constant"``), the own ``K_hat``'s time-average (``"flattened"``: its level, no shape) its time course on ``constant_stiffness``'s level (``"recentred"``: its shape, not its level) or the population mean's time course there (``"recentred-mean"``) as the prior, the last four with the episode's own expert: the controls |
    | ``constant_stiffness`` | ``None`` | N/m (3x3 SPD), the prior (``"constant"``) or the prior's level (``"recentred"``, ``"recentred-mean"``) of ``stiffness_source`` (a base that is not the human's) |
    | ``observed_prior`` | ``None`` | the source whose ``K_hat`` the observation shows (``None``: ``stiffness_source``'s); ``"mean"`` with the own prior in use separates observing the prior from being corrected from it, ``"none"`` holds the prior's fields at zero (controls) |
    | ``damping_ratio`` | ``1.0`` | ``zeta`` of the impedance |
    | ``control_dt`` | ``0.05`` | s per control step (20 Hz) |
    | ``physics_timestep`` | ``0.003125`` | s per physics step (16 per control step) |
    | ``task`` | ``TaskConfig()`` | task constants and randomisation ranges; its ``stiffness_gain`` ``None`` is the robot's teleimpedance gain (1.9 floating peg, 2.6 arm; v4's arm 3.4, ``robot_gains``) |
    | ``progress_weight``, ``success_bonus``, ``force_weight``, ``failure_penalty``, ``prior_weight`` | 1, 5, 0.5, 5, 0.1 | reward weights |
    | ``render_mode`` | ``None`` | ``"rgb_array"`` draws the stiffness ellipsoid at the peg |
    | ``config`` | ``None`` | an ``envs.config.EnvConfig`` (the whole tree; ``None``: the defaults); the flat kwargs above are its paths' aliases (``residual_frame`` is ``mode.residual_frame``), applied over it where they differ from their defaults |
    | ``overrides`` | ``None`` | dotted paths over both (``{"mode.residual_frame": "task", "task.strategy.push_lean": (0.08, 0.12)}``); ``env.config`` is the result |
    """

    task_name = "peg_in_hole"
    default_config = DEFAULT

    def __init__(
        self,
        mode: str = DEFAULT.mode.name,
        robot: str = DEFAULT.robot,
        residual_rotation: bool = DEFAULT.mode.residual_rotation,
        beta: float = DEFAULT.mode.beta,
        max_rotation: float = DEFAULT.mode.max_rotation,
        stiffness_range: tuple[float, float] = DEFAULT.mode.stiffness_range,
        origin_stiffness: np.ndarray | None = DEFAULT.mode.origin_stiffness,
        residual_parameterization: str = DEFAULT.mode.residual_parameterization,
        residual_frame: str = DEFAULT.mode.residual_frame,
        residual_bounds: tuple[float, float] = DEFAULT.mode.residual_bounds,
        stiffness_source: str = DEFAULT.prior.stiffness_source,
        observed_prior: str | None = DEFAULT.prior.observed_prior,
        constant_stiffness: np.ndarray | None = DEFAULT.prior.constant_stiffness,
        damping_ratio: float = DEFAULT.controller.damping_ratio,
        control_dt: float = DEFAULT.controller.control_dt,
        physics_timestep: float = DEFAULT.controller.physics_timestep,
        task: TaskConfig | None = None,  # None: the tree's, TaskConfig()
        progress_weight: float = DEFAULT.reward.progress_weight,
        success_bonus: float = DEFAULT.reward.success_bonus,
        force_weight: float = DEFAULT.reward.force_weight,
        failure_penalty: float = DEFAULT.reward.failure_penalty,
        prior_weight: float = DEFAULT.reward.prior_weight,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
        config: EnvConfig | None = None,
        overrides: Mapping[str, Any] | None = None,
    ):
        if task is not None and not isinstance(task, TaskConfig):
            raise ValueError(f"task must be a TaskConfig, got {type(task).__name__}")
        flat = {name: value for name, value in locals().items() if name in FLAT_PATHS}
        super().__init__(self.resolve_config(config, overrides, **flat), render_mode, width, height)
        # A pickle rebuilds the env from its whole config tree (the flat kwargs are in it).
        EzPickle.__init__(
            self, config=self.config, render_mode=render_mode, width=width, height=height
        )
        self.observation_structure = observation_structure(self.action_mode.observes_prior)
        size = self._observation_size()
        self.task = PegInHoleTask(self.model, self.data, self.task_config)
        stalls = self.task_config.stall_seconds is not None
        self._stall = StallCheck(self.task_config, self.dt) if stalls else None
        self._obs = np.zeros(size)
        self._last_obs = np.zeros(size)

    def _observation_size(self) -> int:
        return observation_size(self.action_mode.observes_prior)

    def reset_model(self) -> np.ndarray:
        episode = self._start_episode()
        self.task.apply(episode)
        self._nominal_hole = episode.nominal_hole
        qpos, qvel = self.robot.place(episode.reference[0], self.np_random)
        # The state first (an arm's damping needs its inertia there), then the step-0 impedance,
        # then the sensors: the tare depends on this episode only; the cable pulls from the first
        # step on (after the tare).
        self.data.xfrc_applied[self.robot.tool_id, :] = 0.0
        self.set_state(qpos, qvel)
        self._apply(np.zeros(self.action_space.shape), 0)
        mujoco.mj_forward(self.model, self.data)
        self._wrench_bias = self.robot.wrench().copy()
        self.data.xfrc_applied[self.robot.tool_id, :3] = episode.tether_force
        self._depth = self.task.depth(self.robot.tip)
        if self._stall is not None:
            self._stall.reset(self._depth)
        self._last_obs = self._get_obs()
        return self._last_obs

    def _get_reset_info(self) -> dict:
        return self._info({})

    def step(self, action):
        eigenvalues, axes = self._command(action)
        robot = self.robot
        physics = self.task.advance(
            self.frame_skip,
            robot.tip,
            robot.actuator_torque,
            robot.torque_limit,
            self.controller.ctrl,
            self.controller.ctrl_step,
        )
        unstable = self._unstable()
        if unstable:
            obs, depth = self._last_obs.copy(), self._depth
            success, failure = False, None
        else:
            obs, depth = self._get_obs(), physics.depth
            success, failure = physics.success, physics.failure
        frictional = self.task_config.friction is not None  # v4: its contacts' load, its stall
        if frictional:
            normal, friction_use = self.task.contact_load()
            ended = unstable or success or failure is not None
            if self._stall is not None and not ended and self._stalled(depth, normal, friction_use):
                failure = "stall"
        reward, terms = self._get_rew(
            depth, physics.peak_force, success, failure, eigenvalues, axes
        )
        self._depth, self._last_obs = depth, obs
        terminated = success or failure is not None
        truncated = unstable or (self._step >= self.n_steps and not terminated)
        info = self._info(terms)
        info["is_success"] = success
        info["failure"] = failure
        info["timeout"] = truncated and not unstable
        info["physics_unstable"] = unstable
        info["contact_force"] = physics.peak_force
        info["lateral_force"] = physics.peak_lateral
        if frictional:  # v4's keys (v3's info stays v3's)
            info["normal_force"] = physics.peak_normal
            info["friction_coefficient"] = self.task.friction_coefficient
            info["friction_use"] = friction_use
        info["depth"] = depth
        info["torque_saturated"] = physics.saturated_substeps > 0
        info["joint_speed_ratio"] = robot.joint_speed_ratio()
        return obs, reward, terminated, truncated, info

    def _stalled(self, depth: float, normal: float, friction_use: float) -> bool:
        """The stall check of a control step's end (``StallCheck``): the push is the reference's
        depth beyond the tip's, the peg held when its tip is slower than the check's bound."""
        if not self._stall.held(normal, friction_use):  # most steps: the rest is not needed
            return self._stall.update(depth, False)
        lag = self.task.depth(self._reference[self._k()]) - depth
        speed = float(np.linalg.norm(self.robot.tip_velocity()))
        return self._stall.update(depth, self._stall.pushing(lag, normal, friction_use, speed))

    def _get_rew(self, depth, force, success, failure, eigenvalues, axes):
        config, distance = self.task_config, None
        if self.action_mode.penalises_prior:
            k = self._k() - 1
            prior = self._prior
            distance = log_distance(eigenvalues, axes, prior.eigenvalues[k], prior.axes[k])
        terms = reward_terms(
            self.config.reward,
            depth - self._depth,
            config.success_depth,
            force / config.force_limit,
            success,
            failure is not None,
            distance,
        )
        return float(sum(terms.values())), terms

    def _info(self, terms: dict) -> dict:
        info = dict(terms)
        info["stiffness"] = self.controller.stiffness()
        info["subject"] = self.episode.subject
        info["step"] = self._step
        return info

    def _get_obs(self) -> np.ndarray:
        """Filled in place (the layout is ``envs.observation``'s, the docstring's table), returned
        as a copy."""
        k, robot, controller = self._k(), self.robot, self.controller
        kernels.observation(
            robot.tip,
            self._nominal_hole,
            robot.tip_velocity(),
            robot.tool_rotation(),
            robot.wrench(),
            self._wrench_bias,
            self._reference[k],
            k / self.n_steps,
            controller.eigenvalues,
            controller.axes,
            self._prior_obs[k],
            self._obs,
        )
        return self._obs.copy()
