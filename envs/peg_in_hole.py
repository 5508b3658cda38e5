"""Peg-in-hole under Cartesian impedance control with a human stiffness prior."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco import MujocoEnv
from gymnasium.utils import EzPickle

from envs.stiffness import (
    MODES,
    LogEigenRange,
    canonical_axes,
    diagonal_stiffness,
    full_stiffness,
    full_stiffness_action,
    residual_stiffness,
)
from envs.task import PEG_HALF_WIDTH, Episode, TaskConfig, sample_episode
from human_prior.model import compose_spd

ASSET = Path(__file__).parent / "assets" / "peg_in_hole.xml"
NOMINAL_HALF_GAP = 0.0105  # m, inner wall faces in the XML
WALLS = {"wall_px": (1, 0), "wall_nx": (-1, 0), "wall_py": (0, 1), "wall_ny": (0, -1)}
SEALS = {"seal_px": (1, 0), "seal_nx": (-1, 0), "seal_py": (0, 1), "seal_ny": (0, -1)}
SEAL_RADIUS = 0.001  # m, the capsules in the XML


_TRIU = np.triu_indices(3)


class PegInHoleEnv(MujocoEnv, EzPickle):
    r"""
    ## Description
    A floating square peg (20 x 20 mm) held by a Cartesian impedance controller is inserted into a
    chamfered hole with a seal ring 10 mm down (its squeeze needs an axial push against friction),
    whose pose differs from the one the reference was planned on. The reference
    path and the prior stiffness come from a human demonstration: the arm endpoint stiffness model
    of Wu et al. turns the demonstrator's posture and EMG into ``K_hat(t)`` (``human_prior``). The
    policy fine-tunes (``residual``), replaces while being pulled towards (``prior``), or chooses
    from nothing (``scratch``, ``diagonal``) the stiffness ``K``. MuJoCo evaluates
    ``F = K (x_ref - x) + D (xdot_ref - xdot)`` at every physics step through three actuators along
    ``K``'s principal axes, with ``D`` critically damped from ``K`` and the effective mass
    (``D = V diag(2 zeta sqrt(lambda_i m)) V^T``); gravity is compensated. Rotational impedance is
    fixed (wrist springs). Units are SI throughout.

    ## Action Space
    ``Box(-1, 1)``; out-of-range actions are clipped to the box, NaN or infinite actions raise
    ``ValueError``. With eigenvalues ``lambda`` and task-frame axes ``V``, ``K = V diag(lambda) V^T``:

    | mode | shape | meaning |
    |------|-------|---------|
    | ``residual`` | (6,) or (3,) | ``lambda_i = lambda_hat_i exp(beta a_i)`` along the prior's axes, which turn by the rotation vector ``max_rotation * a[3:6]`` (omitted with ``residual_rotation=False``); ``a = 0`` is exactly the pure model |
    | ``prior`` | (6,) | as ``scratch``; the prior is observed and a penalty pulls ``K`` towards it |
    | ``scratch`` | (6,) | ``log lambda`` spans ``[log k_min, log k_max]`` linearly in ``a[:3]``; ``V`` is the rotation ``(pi/2) a[3:6]`` |
    | ``diagonal`` | (3,) | task-frame diagonal gains, log scale in ``[k_min, k_max]`` (robosuite's ``variable_kp``) |

    ## Observation Space
    ``Box(-inf, inf, float64)``, SI units, always finite:

    | index | observation | unit |
    |-------|-------------|------|
    | 0-2 | peg tip position relative to the nominal hole | m |
    | 3-5 | peg tip velocity | m/s |
    | 6-8 | wrist angles (x, y, z hinges) | rad |
    | 9-14 | wrist force/torque sensor, tared at reset | N, N m |
    | 15-17 | reference minus peg tip position | m |
    | 18 | phase ``t / T`` | - |
    | 19-24 | ``log K`` in use (upper triangle, K in N/m) | - |
    | 25-27 | prior's log-eigenvalues (``residual``, ``prior`` only) | - |
    | 28-36 | prior's axes, column-major, signs canonical (``residual``, ``prior`` only) | - |

    ## Rewards
    ``reward = reward_progress + reward_success + reward_force + reward_failure + reward_prior``,
    each term in ``info``:
    - ``reward_progress``: ``progress_weight`` x increase of insertion depth / ``success_depth``;
    - ``reward_success``: ``success_bonus`` on the step the peg reaches ``success_depth``;
    - ``reward_force``: ``-force_weight`` x (contact force / force limit)^2;
    - ``reward_failure``: ``-failure_penalty`` when the force limit is exceeded;
    - ``reward_prior``: ``-prior_weight`` x ``||log K - log K_hat||_F`` (``prior`` mode only).

    ## Starting State
    The peg hangs 30 mm above the nominal hole (plus 0.5 mm of noise) at rest. Per episode
    (``reset(seed=...)`` makes it reproducible): subject (Table 1's A-D), demonstration (segment
    lengths, posture, elbow swivel, co-contraction level), the expert's stiffness style, the
    hole's lateral offset and tilt, clearance, peg-hole friction and the robot's joint friction.

    ## Episode End
    Decided by the physics state alone, identically in every mode:
    - success (terminated, ``info["is_success"]``): the peg tip at least ``success_depth`` inside
      the hole along its axis;
    - failure (terminated, ``info["failure"] == "force"``): at a control step, the net contact
      force on the peg above ``force_limit`` or its side load (the part across the hole's axis,
      ``info["lateral_force"]``) above ``lateral_force_limit``;
    - truncation: the time limit (``episode_seconds``), or a physics blow-up (non-finite state or a
      MuJoCo warning; ``info["physics_unstable"]``).

    ## Arguments
    | argument | default | description |
    |----------|---------|-------------|
    | ``mode`` | ``"residual"`` | one of ``residual``, ``prior``, ``scratch``, ``diagonal`` |
    | ``residual_rotation`` | ``True`` | residual mode may turn the prior's axes |
    | ``beta`` | ``1.0`` | residual eigenvalue scale: factors in ``[e^-beta, e^beta]`` |
    | ``max_rotation`` | ``0.6`` | rad, residual axis rotation bound per component |
    | ``stiffness_range`` | ``(30, 8000)`` | N/m, eigenvalue range of ``scratch``/``prior``/``diagonal`` |
    | ``damping_ratio`` | ``1.0`` | ``zeta`` of the impedance |
    | ``frame_skip`` | ``25`` | physics steps (2 ms) per control step: 20 Hz control |
    | ``task`` | ``TaskConfig()`` | task constants and randomisation ranges |
    | ``progress_weight``, ``success_bonus``, ``force_weight``, ``failure_penalty``, ``prior_weight`` | 1, 5, 0.5, 5, 0.1 | reward weights |
    | ``render_mode`` | ``None`` | ``"rgb_array"`` draws the stiffness ellipsoid at the peg |
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        mode: str = "residual",
        residual_rotation: bool = True,
        beta: float = 1.0,
        max_rotation: float = 0.6,
        stiffness_range: tuple[float, float] = (30.0, 8000.0),
        damping_ratio: float = 1.0,
        frame_skip: int = 25,
        task: TaskConfig | None = None,
        progress_weight: float = 1.0,
        success_bonus: float = 5.0,
        force_weight: float = 0.5,
        failure_penalty: float = 5.0,
        prior_weight: float = 0.1,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
    ):
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        if not (0 < stiffness_range[0] < stiffness_range[1]):
            raise ValueError(
                f"stiffness_range must be (low, high) with 0 < low < high, got {stiffness_range}"
            )
        for name, value in (
            ("beta", beta),
            ("max_rotation", max_rotation),
            ("damping_ratio", damping_ratio),
        ):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be positive, got {value}")
        if int(frame_skip) < 1:
            raise ValueError(f"frame_skip must be >= 1, got {frame_skip}")
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        EzPickle.__init__(
            self,
            mode,
            residual_rotation,
            beta,
            max_rotation,
            stiffness_range,
            damping_ratio,
            frame_skip,
            task,
            progress_weight,
            success_bonus,
            force_weight,
            failure_penalty,
            prior_weight,
            render_mode,
            width,
            height,
        )
        self.mode = mode
        self.residual_rotation = residual_rotation
        self.beta = beta
        self.max_rotation = max_rotation
        self.eigen_range = LogEigenRange(*stiffness_range)
        self.damping_ratio = damping_ratio
        self.task = TaskConfig() if task is None else task
        self.weights = dict(
            progress=progress_weight,
            success=success_bonus,
            force=force_weight,
            failure=failure_penalty,
            prior=prior_weight,
        )
        self.sees_prior = mode in ("residual", "prior")
        obs_size = 37 if self.sees_prior else 25
        observation_space = spaces.Box(-np.inf, np.inf, shape=(obs_size,), dtype=np.float64)
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / (0.002 * frame_skip)))}
        MujocoEnv.__init__(
            self,
            str(ASSET),
            int(frame_skip),
            observation_space=observation_space,
            render_mode=render_mode,
            width=width,
            height=height,
        )
        self.n_steps = int(round(self.task.episode_seconds / self.dt))
        self._lookup_ids()
        self.mass = float(self.model.body_subtreemass[self.handle_id])
        self._damping_gain = 2.0 * self.damping_ratio * np.sqrt(self.mass)  # c = gain sqrt(lambda)
        self._renderer: mujoco.Renderer | None = None
        self.episode: Episode | None = None
        self._last_obs = np.zeros(obs_size)

    # -- set-up -----------------------------------------------------------------------------
    def _set_action_space(self) -> spaces.Box:
        size = (
            3
            if self.mode == "diagonal" or (self.mode == "residual" and not self.residual_rotation)
            else 6
        )
        self.action_space = spaces.Box(-1.0, 1.0, shape=(size,), dtype=np.float32)
        return self.action_space

    def _lookup_ids(self) -> None:
        name = mujoco.mj_name2id
        obj = mujoco.mjtObj
        self.handle_id = name(self.model, obj.mjOBJ_BODY, "handle")
        self.hole_id = name(self.model, obj.mjOBJ_BODY, "hole")
        self.tcp_id = name(self.model, obj.mjOBJ_SITE, "tcp")
        self.wall_ids = {w: name(self.model, obj.mjOBJ_GEOM, w) for w in WALLS}
        self.seal_ids = {w: name(self.model, obj.mjOBJ_GEOM, w) for w in SEALS}
        self.peg_geom_id = name(self.model, obj.mjOBJ_GEOM, "peg")
        self.peg_body_id = name(self.model, obj.mjOBJ_BODY, "peg")
        self.slide_dofs = [
            self.model.jnt_dofadr[name(self.model, obj.mjOBJ_JOINT, j)] for j in "xyz"
        ]
        self.ft_force_adr = self.model.sensor_adr[name(self.model, obj.mjOBJ_SENSOR, "ft_force")]
        self.nominal_wall_pos = {w: self.model.geom_pos[i].copy() for w, i in self.wall_ids.items()}
        # Views into MuJoCo's buffers, fetched once: the control loop touches them every step.
        model, data = self.model, self.data
        self._gear, self._gain, self._bias = (
            model.actuator_gear,
            model.actuator_gainprm,
            model.actuator_biasprm,
        )
        self._ctrl, self._qpos, self._qvel = data.ctrl, data.qpos, data.qvel
        self._tip = data.site_xpos[self.tcp_id]
        self._peg_contact = data.cfrc_ext[self.peg_body_id, 3:]
        self._hole_xpos, self._hole_xmat = data.xpos[self.hole_id], data.xmat[self.hole_id]
        self._wrench_view = data.sensordata[self.ft_force_adr : self.ft_force_adr + 6]
        self._warnings = [
            data.warning[int(w)]
            for w in (
                mujoco.mjtWarning.mjWARN_BADQACC,
                mujoco.mjtWarning.mjWARN_BADQVEL,
                mujoco.mjtWarning.mjWARN_BADQPOS,
            )
        ]

    # -- the stiffness in use ----------------------------------------------------------------
    def action_to_stiffness(self, action: np.ndarray, step: int) -> tuple[np.ndarray, np.ndarray]:
        """Eigenvalues and task-frame axes that ``action`` commands at control step ``step``."""
        if self.mode == "residual":
            return residual_stiffness(
                action,
                self.episode.prior_eigenvalues[step],
                self.episode.prior_axes[step],
                self.beta,
                self.max_rotation,
            )
        if self.mode == "diagonal":
            return diagonal_stiffness(action, self.eigen_range)
        return full_stiffness(action, self.eigen_range)

    def stiffness_to_action(self, K: np.ndarray) -> np.ndarray:
        """The action that commands ``K`` (exact within the mode's range; for ``residual`` the
        projection of ``K`` on the prior's current axes, for ``diagonal`` its diagonal)."""
        K = np.asarray(K, dtype=float)
        if self.mode == "diagonal":
            return self.eigen_range.to_unit(np.diag(K)).astype(np.float32)
        if self.mode in ("prior", "scratch"):
            return full_stiffness_action(K, self.eigen_range).astype(np.float32)
        axes = self.episode.prior_axes[self._step_index()]
        along = np.einsum("ji,jk,ki->i", axes, K, axes)
        unit = np.log(along / self.episode.prior_eigenvalues[self._step_index()]) / self.beta
        action = np.zeros(self.action_space.shape)
        action[:3] = np.clip(unit, -1.0, 1.0)
        return action.astype(np.float32)

    def reference_action(self, kind: str, stiffness: np.ndarray | None = None) -> np.ndarray:
        """The action that commands a reference stiffness now: ``"prior"`` (``K_hat``; zero in
        residual mode), ``"expert"`` (``K_star``) or ``"constant"`` (``stiffness``). Used by the
        non-learned baselines in ``agents``."""
        if kind == "prior":
            if self.mode == "residual":
                return np.zeros(self.action_space.shape, dtype=np.float32)
            return self.stiffness_to_action(self.prior_stiffness)
        if kind == "expert":
            return self.stiffness_to_action(self.expert_stiffness)
        if kind == "constant":
            if stiffness is None:
                raise ValueError("stiffness is required for kind='constant'")
            return self.stiffness_to_action(stiffness)
        raise ValueError(f"kind must be 'prior', 'expert' or 'constant', got {kind!r}")

    def _step_index(self) -> int:
        return min(self._step, self.n_steps)

    @property
    def prior_stiffness(self) -> np.ndarray:
        """``K_hat`` at the current control step (N/m, task frame): privileged, for baselines and
        evaluation."""
        k = self._step_index()
        return compose_spd(self.episode.prior_eigenvalues[k], self.episode.prior_axes[k])

    @property
    def expert_stiffness(self) -> np.ndarray:
        """``K_star`` at the current control step: what the skilled demonstrator used."""
        k = self._step_index()
        return compose_spd(self.episode.expert_eigenvalues[k], self.episode.expert_axes[k])

    def _apply_impedance(self, eigenvalues: np.ndarray, axes: np.ndarray, step: int) -> None:
        damping = self._damping_gain * np.sqrt(eigenvalues)
        self._gear[:, :3] = axes.T
        self._gain[:, 0] = eigenvalues
        self._bias[:, 1] = -eigenvalues
        self._bias[:, 2] = -damping
        # lambda (ctrl - v.x) - c v.xdot with ctrl = v.x_ref + (c / lambda) v.xdot_ref
        projected = axes.T @ self._reference_pair[step]  # (3, 2): v.x_ref and v.xdot_ref
        self._ctrl[:] = projected[:, 0] + damping / eigenvalues * projected[:, 1]
        self._eigenvalues, self._axes = eigenvalues, axes

    # -- Gymnasium API ------------------------------------------------------------------------
    def reset_model(self) -> np.ndarray:
        self.episode = sample_episode(self.np_random, self.task, self.dt, self.n_steps)
        episode = self.episode
        self._reference_pair = np.stack((episode.reference, episode.reference_velocity), axis=-1)
        if self.sees_prior:
            canonical = np.stack([canonical_axes(a) for a in episode.prior_axes])
            self._prior_obs = np.concatenate(
                (
                    np.log(episode.prior_eigenvalues),
                    np.swapaxes(canonical, 1, 2).reshape(len(canonical), 9),
                ),
                axis=1,
            )
        self.model.body_pos[self.hole_id] = episode.hole_position
        quat = np.zeros(4)
        mujoco.mju_euler2Quat(quat, np.array([*episode.hole_tilt, 0.0]), "xyz")
        self.model.body_quat[self.hole_id] = quat
        # The compiler moved each mesh geom's frame to the mesh centroid: shift from there.
        shift = PEG_HALF_WIDTH + episode.clearance - NOMINAL_HALF_GAP
        for wall, geom_id in self.wall_ids.items():
            direction = np.array([*WALLS[wall], 0.0])
            self.model.geom_pos[geom_id] = self.nominal_wall_pos[wall] + shift * direction
        seal_axis = PEG_HALF_WIDTH + SEAL_RADIUS - episode.seal_interference
        for seal, geom_id in self.seal_ids.items():
            self.model.geom_pos[geom_id][:2] = seal_axis * np.array(SEALS[seal])
        self.model.geom_friction[self.peg_geom_id, 0] = episode.friction
        self.model.dof_frictionloss[self.slide_dofs] = episode.joint_friction
        qpos = self.init_qpos.copy()
        qpos[:3] = episode.reference[0] - self.model.body_pos[self.handle_id]
        qpos[:2] += self.np_random.uniform(-5e-4, 5e-4, size=2)
        self._step = 0
        # The step-0 impedance is in place before the state is set, so the sensor tare below
        # depends on this episode only (not on the actuators left by the previous one).
        self._apply_impedance(*self.action_to_stiffness(np.zeros(self.action_space.shape), 0), 0)
        self.set_state(qpos, np.zeros_like(self.init_qvel))
        self._wrench_bias = self._wrench_view.copy()
        self._depth = self._insertion_depth()
        self._last_obs = self._get_obs()
        return self._last_obs

    def _get_reset_info(self) -> dict:
        return self._info({})

    def step(self, action):
        action = np.asarray(action, dtype=float).reshape(self.action_space.shape)
        if not np.isfinite(action).all():
            raise ValueError(f"action must be finite, got {action}")
        action = np.clip(action, -1.0, 1.0)
        eigenvalues, axes = self.action_to_stiffness(action, self._step)
        self._apply_impedance(eigenvalues, axes, self._step)
        self._step += 1
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        unstable = self._unstable()
        if unstable:
            obs, force, lateral, depth = self._last_obs.copy(), 0.0, 0.0, self._depth
            success = failed = False
        else:
            obs = self._get_obs()
            force, lateral = self._contact_force()
            depth = self._insertion_depth()
            success = depth >= self.task.success_depth and self._inside_hole()
            failed = force > self.task.force_limit or lateral > self.task.lateral_force_limit
        reward, terms = self._get_rew(depth, force, success, failed, eigenvalues, axes)
        self._depth = depth
        self._last_obs = obs
        truncated = unstable or (self._step >= self.n_steps and not (success or failed))
        info = self._info(terms)
        info.update(
            is_success=success,
            failure="force" if failed else None,
            timeout=truncated and not unstable,
            physics_unstable=unstable,
            contact_force=force,
            lateral_force=lateral,
            depth=depth,
        )
        return obs, reward, success or failed, truncated, info

    def _get_rew(self, depth, force, success, failed, eigenvalues, axes):
        w = self.weights
        terms = {
            "reward_progress": w["progress"] * (depth - self._depth) / self.task.success_depth,
            "reward_success": w["success"] * float(success),
            "reward_force": -w["force"] * min(force / self.task.force_limit, 2.0) ** 2,
            "reward_failure": -w["failure"] * float(failed),
            "reward_prior": 0.0,
        }
        if self.mode == "prior":
            log_K = compose_spd(np.log(eigenvalues), axes)
            k = self._step_index() - 1
            log_prior = compose_spd(
                np.log(self.episode.prior_eigenvalues[k]), self.episode.prior_axes[k]
            )
            terms["reward_prior"] = -w["prior"] * float(np.linalg.norm(log_K - log_prior))
        return float(sum(terms.values())), terms

    def _info(self, terms: dict) -> dict:
        return dict(terms) | {
            "stiffness": compose_spd(self._eigenvalues, self._axes),
            "subject": self.episode.subject,
            "step": self._step,
        }

    def _get_obs(self) -> np.ndarray:
        k = self._step_index()
        tip = self._tip
        log_K = (self._axes * np.log(self._eigenvalues)) @ self._axes.T
        parts = [
            tip,
            self._qvel[:3],
            self._qpos[3:6],
            self._wrench(),
            self.episode.reference[k] - tip,
            (k / self.n_steps,),
            log_K[_TRIU],
        ]
        if self.sees_prior:
            parts.append(self._prior_obs[k])
        return np.concatenate(parts)

    def _contact_force(self) -> tuple[float, float]:
        """Magnitude of the net contact force on the peg and of its component across the hole's
        axis, the side load (N)."""
        fx, fy, fz = self._peg_contact
        axis = self._hole_xmat[2::3]  # the hole frame's z axis in world coordinates
        along = fx * axis[0] + fy * axis[1] + fz * axis[2]
        total_sq = fx * fx + fy * fy + fz * fz
        return math.sqrt(total_sq), math.sqrt(max(total_sq - along * along, 0.0))

    def _wrench(self) -> np.ndarray:
        """Wrist force/torque sensor reading, tared at reset like a real sensor (the peg's weight
        is removed)."""
        return self._wrench_view - self._wrench_bias

    def _tip_in_hole_frame(self) -> np.ndarray:
        return (self._tip - self._hole_xpos) @ self._hole_xmat.reshape(3, 3)

    def _insertion_depth(self) -> float:
        """Depth of the peg tip below the hole's top face, along the hole's axis (m, >= 0)."""
        return max(-float(self._tip_in_hole_frame()[2]), 0.0)

    def _inside_hole(self) -> bool:
        x, y, _ = self._tip_in_hole_frame()
        return abs(x) < PEG_HALF_WIDTH and abs(y) < PEG_HALF_WIDTH

    def _unstable(self) -> bool:
        """A MuJoCo divergence warning (MuJoCo then resets the state) or a non-finite state."""
        if any(warning.number for warning in self._warnings):
            return True
        return not (np.isfinite(self._qpos).all() and np.isfinite(self._qvel).all())

    # -- rendering ----------------------------------------------------------------------------
    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, self.height, self.width)
        self._renderer.update_scene(self.data, camera="side")
        scene = self._renderer.scene
        if scene.ngeom < scene.maxgeom:
            # The stiffness ellipsoid: semi-axes proportional to the eigenvalues (15 mm for the
            # largest), along the principal axes, at the peg tip.
            size = 0.015 * self._eigenvalues / self._eigenvalues.max()
            mujoco.mjv_initGeom(
                scene.geoms[scene.ngeom],
                mujoco.mjtGeom.mjGEOM_ELLIPSOID,
                size,
                self.data.site_xpos[self.tcp_id],
                self._axes.ravel(),
                np.array([0.1, 0.5, 1.0, 0.35]),
            )
            scene.ngeom += 1
        return self._renderer.render()

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close()
