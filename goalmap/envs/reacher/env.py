"""The Reacher environments: Gymnasium classes for the goal and the trajectory task."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco.mujoco_env import MujocoEnv
from gymnasium.utils import EzPickle

from goalmap.envs.base import check_action
from goalmap.envs.layouts import REACHER_TARGETS, REACHER_WAYPOINTS, validate_layout
from goalmap.envs.reacher.model import (
    START_QPOS,
    ReacherConfig,
    controls,
    fingertip,
    link_lengths,
    load_model,
    reacher_xml_path,
    targets_touched,
)


class ReacherGoalEnv(MujocoEnv, EzPickle):
    """
    ## Description
    Gymnasium's two-link Reacher arm (MuJoCo) with five targets in fixed
    positions; an instruction names one of them (the paper's MuJoCo reacher,
    section 4.1.1). The model is Gymnasium's own ``reacher.xml``. The agent
    observes only its fingertip. This environment has no reward: instruction
    following is scored by the task's metric (see ``goalmap.make_task``).

    ## Action Space
    ``Box(-1, 1, (2,), float32)``: the torques of the shoulder and elbow
    joints (gear 200). With ``action_space="alt"``: the same box, mapped to
    the actuators swapped, the first negated, at half the gear. Actions
    outside the bounds are clipped; a non-finite action raises ``ValueError``.

    ## Observation Space
    ``Box(-0.21, 0.21, (2,), float32)``: the fingertip ``(x, y)``; the reach
    radius is 0.21.

    ## Rewards
    None (always ``0.0``). ``info`` carries the metric terms.

    ## Starting State
    Joint angles 0 (arm along ``+x``, fingertip at ``(0.21, 0)``), zero
    velocity; with ``start_noise > 0``, uniform noise of that half-width on
    the joint angles.

    ## Episode End
    - Termination: the fingertip is within ``r_touch`` of a target.
    - Truncation: ``max_steps`` steps.

    ## Info
    ``dist_targets``, ``touched_target`` (index or -1) and, for the trajectory
    task, ``dist_waypoints``.

    ## Arguments
    | Parameter | Default | Description |
    |---|---|---|
    | `targets` | `None` | `(k, 2)` target positions; `None` for the default five |
    | `action_space` | `"default"` | `"default"` or `"alt"` |
    | `frame_skip` | `2` | MuJoCo steps per environment step |
    | `max_steps` | `15` | step limit |
    | `r_touch` | `0.015` | touch radius of a target |
    | `start_noise` | `0.0` | half-width of the start noise on the joint angles |
    | `render_mode` | `None` | `None` or `"rgb_array"` |

    ## Version History
    - v0: first version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}
    has_waypoints = False
    environment_name = "reacher"

    def __init__(
        self,
        targets=None,
        action_space: str = "default",
        frame_skip: int = 2,
        max_steps: int = 15,
        r_touch: float = 0.015,
        start_noise: float = 0.0,
        render_mode: str | None = None,
        waypoints=None,
        width: int = 480,
        height: int = 480,
    ):
        EzPickle.__init__(
            self, targets, action_space, frame_skip, max_steps, r_touch, start_noise, render_mode,
            waypoints, width, height,
        )
        self.cfg = ReacherConfig(
            frame_skip=frame_skip, max_steps=max_steps, r_touch=r_touch, start_noise=start_noise,
            action_space=action_space,
        )
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        reach = sum(link_lengths(load_model()))
        start = fingertip(START_QPOS, link_lengths(load_model()))
        self.targets = validate_layout(
            REACHER_TARGETS if targets is None else targets, name="targets", low=-reach,
            high=reach, start=start, min_start_distance=r_touch, max_radius=reach,
        )
        if self.has_waypoints:
            self.waypoints = validate_layout(
                REACHER_WAYPOINTS if waypoints is None else waypoints, name="waypoints",
                low=-reach, high=reach, start=start, min_start_distance=0.0, max_radius=reach,
            )
        elif waypoints is not None:
            raise ValueError("waypoints are only used by the trajectory task (ReacherTraj-v0)")
        else:
            self.waypoints = np.zeros((0, 2))
        observation_space = spaces.Box(-reach, reach, (2,), np.float32)
        dt = load_model().opt.timestep * frame_skip
        self.metadata = {**type(self).metadata, "render_fps": int(np.round(1.0 / dt))}
        MujocoEnv.__init__(
            self, reacher_xml_path(), frame_skip, observation_space=observation_space,
            render_mode=render_mode, width=width, height=height,
            default_camera_config={"trackbodyid": 0, "distance": 0.9, "elevation": -90.0},
        )
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.lengths = link_lengths(self.model)
        self._t = 0
        self._state = "new"  # "new" (never reset), "running" or "ended"

    def _tip(self) -> np.ndarray:
        return fingertip(self.data.qpos[:2], self.lengths)

    def _info(self, tip, dist):
        touched = int(np.argmin(dist)) if dist.min() <= self.cfg.r_touch else -1
        info = {"dist_targets": dist, "touched_target": touched, "t": self._t}
        if self.has_waypoints:
            info["dist_waypoints"] = np.linalg.norm(self.waypoints - tip, axis=1)
        return info

    def reset_model(self):
        qpos = self.init_qpos.copy()
        qpos[:2] = START_QPOS
        if self.cfg.start_noise > 0:
            qpos[:2] += self.np_random.uniform(-self.cfg.start_noise, self.cfg.start_noise, size=2)
        qpos[2:] = 0.0  # the XML's own target body is unused
        self.set_state(qpos, np.zeros_like(self.init_qvel))
        self._t = 0
        return self._tip().astype(np.float32)

    def reset(self, *, seed=None, options=None):
        obs, _ = super().reset(seed=seed, options=options)
        self._state = "running"
        tip = self._tip()
        return obs, self._info(tip, np.linalg.norm(self.targets - tip, axis=1))

    def step(self, action):
        if self._state != "running":
            raise RuntimeError("call reset() before step()" if self._state == "new" else
                               "the episode has ended: call reset() before step()")
        a = check_action(action, 2)
        self.data.qacc_warmstart[:] = 0.0  # as the batched rollout: no warm start carried over
        self.do_simulation(controls(self.cfg, a[None])[0], self.frame_skip)
        self._t += 1
        tip = self._tip()
        dist, touched = targets_touched(self.cfg, self.targets, tip[None])
        terminated = bool(touched[0])
        truncated = (not terminated) and self._t >= self.cfg.max_steps
        if terminated or truncated:
            self._state = "ended"
        return tip.astype(np.float32), 0.0, terminated, truncated, self._info(tip, dist[0])


class ReacherTrajEnv(ReacherGoalEnv):
    """
    ## Description
    Reacher (see ``ReacherGoalEnv``) with two waypoints added to the five
    targets, for the trajectory task: "pass waypoint j, then reach target i".
    Waypoints never end an episode.

    ## Action Space
    As ``ReacherGoalEnv``.

    ## Observation Space
    As ``ReacherGoalEnv``.

    ## Rewards
    None (always ``0.0``).

    ## Starting State
    As ``ReacherGoalEnv``.

    ## Episode End
    As ``ReacherGoalEnv``: a target (not a waypoint) or the step limit.

    ## Arguments
    | Parameter | Default | Description |
    |---|---|---|
    | `targets` | `None` | `(k, 2)` target positions; `None` for the default five |
    | `action_space` | `"default"` | `"default"` or `"alt"` |
    | `frame_skip` | `2` | MuJoCo steps per environment step |
    | `max_steps` | `15` | step limit |
    | `r_touch` | `0.015` | touch radius of a target |
    | `start_noise` | `0.0` | half-width of the start noise on the joint angles |
    | `render_mode` | `None` | `None` or `"rgb_array"` |
    | `waypoints` | `None` | `(m, 2)` waypoint positions; `None` for the default two |

    ## Version History
    - v0: first version.
    """

    has_waypoints = True
