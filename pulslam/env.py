"""The PUL-SLAM exploration task as a gymnasium environment (``pulslam/Explore-v0``).

Importing this module registers ``pulslam/Explore-v0`` with a ``TimeLimit`` of 5,000 steps
(Table 1); ``gymnasium.make("pulslam.env:pulslam/Explore-v0")`` imports it for you.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from pulslam.agent import COLLISION, EXPLORED, SUCCESS, Agent
from pulslam.config import PulslamConfig, load_config
from pulslam.errors import InvalidArgumentError
from pulslam.run import ExplorationRun, check_seed
from pulslam.sims.world import random_free_pose
from pulslam.slam.base import SlamBackend
from pulslam.types import Pose
from pulslam.worldsource import resolve_world_source

ENV_ID = "pulslam/Explore-v0"
"""Gymnasium id under which :class:`ExplorationEnv` is registered."""

ACTION_NAMES = ("forward", "left", "right")
"""Meaning of the paper's discrete actions 0, 1, 2 (``env.actions = "paper"``)."""

__all__ = ["COLLISION", "ENV_ID", "EXPLORED", "SUCCESS", "ExplorationEnv", "register"]


class ExplorationEnv(gym.Env[dict[str, np.ndarray], np.int64]):
    """PUL-SLAM active exploration: drive a lidar robot so its SLAM map grows, efficiently.

    ## Description

    A TurtleBot3-Burger-like robot with a 360° lidar explores a 2D world. Every step the
    simulator moves it, a SLAM backend (``gtsam`` pose graph by default) estimates its pose and
    extends an occupancy grid, and the agent is rewarded for new map area, weighted by the
    pose uncertainty and penalised for distance that adds no area (the paper's PUR reward).
    Lightweight Stagnation Detection (LSD) ends episodes in which the robot stopped making
    progress.

    Observation, action → command, reward and episode end are one
    :class:`pulslam.agent.Agent`, the same object the policy explorer uses at evaluation.

    ## Action Space

    ``Discrete(3)`` (``env.actions = "paper"``, Table 1) or ``Discrete(5)`` (``"extended"``):

    | action | meaning | v (m/s) | ω (rad/s) |
    |---|---|---|---|
    | 0 | forward | 0.2 | 0 |
    | 1 | turn left | 0.2 | +0.4 |
    | 2 | turn right | 0.2 | −0.4 |
    | 3 | turn in place left (extended) | 0 | +0.8 |
    | 4 | turn in place right (extended) | 0 | −0.8 |

    (``env.forward_speed`` / ``env.turn_rate`` / ``env.spin_rate`` in the config.)

    ## Observation Space

    ``Dict({"lidar": Box(0, 1, (N,), float32), "coverage": Box(0, 1, (1,), float32)})``
    (``env.observation = "paper"``), plus ``"guide": Box(-1, 1, (4,), float32)`` for
    ``"frontier"``:

    - ``lidar``: ``ŝ_t``, ``N`` (24) of the 360 ranges divided by the lidar's maximum range,
      ``inf`` (no return) → 1, ``nan`` (invalid / closer than ``range_min``) → 0; sampled
      uniformly (every 15th beam from beam 0, the paper) or, with ``beam_sampling="min"``,
      the minimum over each 15° sector (:func:`pulslam.observation.sample_beams`).
    - ``coverage``: ``c_t``, the SLAM map's known area over the world's free area, clipped to 1.
    - ``guide``: ``[cos β, sin β, min(d / env.guide_range, 1), no_goal]``: bearing β (robot
      frame) of the path to the nearest reachable frontier of the SLAM grid, its length d
      (m), and 1 when no goal is known (:mod:`pulslam.guide`).

    ## Rewards

    ``reward="pur"`` (eq. 1–2)::

        R_t = 1 + tanh(η / f(Σ)) + P_t   if Δc_t > 0
              0.001 + P_t                else if not done
              −100                       otherwise
        P_t = −0.1 · d_t  if Δc_t / d_t < 0.001 and d_t > 0.001, else 0

    with ``Δc_t`` the new map area (m²), ``d_t`` the distance moved according to the SLAM
    estimate (m), ``f(Σ)`` the D-optimality of the pose covariance and ``η = 1``. A step that
    ends the episode by a reason in ``reward.penalised_terminations`` (default: collision and
    LSD's lidar static anomaly) gets −100; LSD's map stagnation, the automatic end of an
    exploration, ends the episode with the step's ordinary reward (add ``"map_stagnation"``
    to that list for the literal "every done is −100"). ``reward="dasl"`` is the DA-SLAM
    baseline: the same without ``P_t``. Every term is in ``info`` (see :mod:`pulslam.reward`).

    ## Starting State

    The robot starts at one of the world's start poses (the simulator's choice, seeded by
    ``reset(seed=)``) or at ``start``; with ``env.start = "random"`` (off by default, as in
    the paper) at a uniformly random free pose and heading at least
    ``env.random_start_clearance`` (0.4 m) from obstacles, drawn from the env's ``np_random``
    (seeded by ``reset(seed=)``). The SLAM map holds the first scan.

    ## Episode End

    Terminated when

    1. the robot collides (``info["termination_reason"] == "collision"``; −100),
    2. LSD detects stagnation (``lsd=True``): ``"lidar_static"`` (eq. 6–10: ``Ω`` consecutive
       scans with cosine similarity > ``α``; −100) or ``"map_stagnation"`` (eq. 11–12: over
       the last ``T`` seconds the map grew slower than ``ε = β·A_env/T_max`` on average while
       commanded to move; not penalised by default, see Rewards);

    with ``lsd.reference = "frontier"`` map stagnation is vetoed while the path to the
    nearest reachable frontier shrinks, and the episode ends as ``"explored"`` (no penalty)
    when no reachable frontier is left; ``lsd.lidar_detector = false`` turns eq. 6–10 off;
    terminated without penalty when ``success_coverage`` is set and ``c_t`` reaches it
    (``"success"``; off by default, as in the paper). Truncated only by the ``TimeLimit``
    wrapper of the registered id (5,000 steps, Table 1).

    ## Info

    ``reward`` terms (``reward_base``, ``reward_uncertainty``, ``path_penalty``,
    ``efficiency``, ``reward_branch``), ``termination_reason`` (``None`` while running),
    ``coverage`` (c_t), ``delta_area`` (Δc_t, m²), ``distance`` (d_t, m), ``d_opt`` (f(Σ)),
    ``collided``, ``true_pose``, ``estimated_pose``, ``covariance``, ``time`` (s), ``step``,
    ``lsd_similarity``, ``lsd_counter``, ``lsd_stagnant_time``, ``action_name``, ``world``
    (the episode's world name, e.g. ``generated:rooms/17``), and with the guide
    ``guide_bearing``, ``guide_distance``, ``guide_has_goal``, ``guide_finished``.

    ## Arguments

    - ``world``: a built-in world name (``env1`` … ``env4``), a world file path, a
      :class:`~pulslam.sims.World`, or a world distribution such as ``"generated:all"``
      (a new procedural world every ``env.world_episodes`` resets,
      :mod:`pulslam.worldsource`). Default ``"env1"`` (the paper's training world).
    - ``backend``: SLAM backend name (``gtsam``, ``odometry``, ``oracle``) or a backend object.
    - ``reward``: ``"pur"`` (default) or ``"dasl"``; ``None`` = ``config.reward.kind``.
    - ``lsd``: enable LSD termination; ``None`` = ``config.lsd.enabled`` (True).
    - ``n_beams`` (24), ``beam_sampling`` (``"uniform"`` | ``"min"``): the observation;
      ``None`` = the config's value.
    - ``dt``: simulated seconds per step (default the simulator's 0.2 s).
    - ``seed``: seed of the first ``reset()`` without a seed.
    - ``config``: a :class:`~pulslam.config.PulslamConfig` (every parameter, incl. the
      simulator's noise settings, LSD's ``α``, ``Ω``, ``T``, ``β`` and the reward constants).
    - ``overrides``: ``"section.key=value"`` strings applied on top of ``config``.
    - ``start``: fixed start pose ``(x, y, θ)``.
    - ``success_coverage``: ``c_t`` that ends an episode successfully (default off).
    - ``render_mode``: ``None`` or ``"rgb_array"`` (SLAM map, true path in green, estimated
      path in blue, current scan in red).

    ## Version History

    - v0: first version (the paper's setup: 24 uniform beams, 3 actions, PUR + LSD). Before
      the first release the map-stagnation defaults changed (mean rate over ``T``, not
      punished like a crash); ``lsd.rate=step`` and ``reward.penalised_terminations=
      [collision,lidar_static,map_stagnation]`` restore the earliest behaviour. Map-aware
      observation, extended actions, world distributions and the frontier reference of LSD
      are options whose defaults keep the paper's setup.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 5}  # noqa: RUF012

    def __init__(
        self,
        world: Any = "env1",
        backend: str | SlamBackend = "gtsam",
        reward: str | None = None,
        lsd: bool | None = None,
        n_beams: int | None = None,
        beam_sampling: str | None = None,
        dt: float | None = None,
        seed: int | None = None,
        config: PulslamConfig | None = None,
        overrides: list[str] | tuple[str, ...] = (),
        start: Pose | None = None,
        success_coverage: float | None = None,
        render_mode: str | None = None,
    ) -> None:
        if config is not None and not isinstance(config, PulslamConfig):
            raise InvalidArgumentError(f"config must be a PulslamConfig or None, got "
                                       f"{type(config).__name__}")
        cfg = PulslamConfig() if config is None else config
        if overrides:
            cfg = load_config(overrides=overrides, base=cfg.model_dump())
        if dt is not None:
            if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
                raise InvalidArgumentError(f"dt must be a number of seconds > 0, got {dt!r}")
            cfg = cfg.model_copy(
                update={"sim": cfg.sim.model_copy(update={"dt": float(dt)})}, deep=True
            )
        self.config = cfg
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InvalidArgumentError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.source = resolve_world_source(world)
        first = self.source.first() if self.source.is_distribution else self.source.world
        self._backend = backend
        self.run = ExplorationRun(first, backend, cfg, seed=seed, start=start)
        self.world = self.run.world
        self.dt = self.run.dt
        self._seed = seed
        self._fixed_start = start
        self._first_reset = True
        self.agent = Agent(cfg, self.world, self.dt, reward_kind=reward, lsd_enabled=lsd,
                           n_beams=n_beams, beam_sampling=beam_sampling,
                           success_coverage=success_coverage)
        self.reward_kind = self.agent.reward_kind
        self.lsd_enabled = self.agent.lsd_enabled
        self.n_beams = self.agent.n_beams
        self.beam_sampling = self.agent.beam_sampling
        self.success_coverage = self.agent.success_coverage
        self.lsd = self.agent.lsd
        self.action_space = self.agent.action_space
        self.observation_space = self.agent.observation_space  # type: ignore[assignment]
        self._reason: str | None = None
        self._episodes_on_world = self.config.env.world_episodes  # draw at the first reset

    # ---------------------------------------------------------------------------- gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode; ``options={"start": (x, y, θ)}`` fixes the start pose.

        With a world distribution (``generated:<family>``) a reset draws a new world from
        the env's ``np_random`` every ``env.world_episodes`` episodes and at every seeded
        reset; its name is ``info["world"]``.
        """
        check_seed(seed)
        seed = None if seed is None else int(seed)  # gymnasium refuses numpy integers
        if seed is None and self._first_reset:
            seed = self._seed
        super().reset(seed=seed)  # seeds np_random (random starts) on the first reset too
        self._first_reset = False
        if self.source.is_distribution and (
            self._episodes_on_world >= self.config.env.world_episodes or seed is not None
        ):
            self._episodes_on_world = 0
            world = self.source.sample(self.np_random)
            sim_seed = int(self.np_random.integers(2**31 - 1)) if seed is None else seed
            self.run = ExplorationRun(world, self._backend, self.config, seed=sim_seed,
                                      start=self._fixed_start)
            self.world = self.run.world
            self.agent.set_world(self.world)
            self.lsd = self.agent.lsd
            seed = sim_seed
        self._episodes_on_world += 1
        start = None if options is None else options.get("start")
        if start is None and self._fixed_start is None and self.config.env.start == "random":
            start = random_free_pose(self.world, self.config.env.random_start_clearance,
                                     self.np_random)
        self.run.reset(seed=seed, start=start)
        self._reason = None
        outcome = self.agent.reset(self.run)
        return outcome.observation, self._with_context(outcome.info)

    def step(
        self, action: Any
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Apply one action for ``dt`` seconds; see the class docstring."""
        v, w = self.agent.command(action)
        report = self.run.step(v, w)
        outcome = self.agent.step(self.run, report, int(action))
        self._reason = outcome.reason
        assert outcome.terms is not None
        info = self._with_context(outcome.info)
        return (outcome.observation, float(outcome.terms.total), outcome.reason is not None,
                False, info)

    def _with_context(self, info: dict[str, Any]) -> dict[str, Any]:
        info["termination_reason"] = self._reason
        info["world"] = self.world.name
        return info

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """``(H, W, 3) uint8`` image of the SLAM map, paths and scan (``rgb_array`` mode)."""
        if self.render_mode != "rgb_array":
            return None
        return render_run(self.run)

    def close(self) -> None:
        """Nothing to release."""


# ------------------------------------------------------------------------------ rendering
_UNKNOWN_RGB = np.array([128, 128, 128], dtype=np.uint8)
_FREE_RGB = np.array([255, 255, 255], dtype=np.uint8)
_OCC_RGB = np.array([0, 0, 0], dtype=np.uint8)
_TRUE_RGB = np.array([0, 170, 0], dtype=np.uint8)
_EST_RGB = np.array([30, 90, 255], dtype=np.uint8)
_SCAN_RGB = np.array([230, 30, 30], dtype=np.uint8)


def _plot_points(img: np.ndarray, px: np.ndarray, colour: np.ndarray, radius: int = 0) -> None:
    h, w = img.shape[:2]
    for dr in range(-radius, radius + 1):
        for dc in range(-radius, radius + 1):
            r = px[:, 0] + dr
            c = px[:, 1] + dc
            ok = (r >= 0) & (r < h) & (c >= 0) & (c < w)
            img[r[ok], c[ok]] = colour


def _polyline(xy: np.ndarray, step: float) -> np.ndarray:
    """Points every ``step`` metres along the polyline ``xy (K, 2)``."""
    if xy.shape[0] < 2:
        return xy
    seg = np.diff(xy, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / step).astype(np.int64))
    t = np.concatenate([np.arange(k) / k for k in n])
    idx = np.repeat(np.arange(seg.shape[0]), n)
    pts = xy[idx] + seg[idx] * t[:, None]
    return np.vstack([pts, xy[-1:]])


def render_run(run: ExplorationRun, min_size: int = 400) -> np.ndarray:
    """``(H, W, 3) uint8``: the SLAM map (unknown grey, free white, occupied black), the true
    path (green), the estimated path (blue) and the current scan at the estimate (red).

    The image spans the world's raster, upscaled by an integer so its long side is at least
    ``min_size`` pixels; the top row is the highest ``y``.
    """
    world = run.world
    grid = run.grid
    res = grid.resolution
    x0, x1, y0, y1 = world.extent
    cols = max(1, math.ceil((x1 - x0) / res))
    rows = max(1, math.ceil((y1 - y0) / res))
    scale = max(1, math.ceil(min_size / max(rows, cols)))
    # sample the SLAM grid at the centres of an image raster aligned with the world
    xs = x0 + (np.arange(cols * scale) + 0.5) * res / scale
    ys = y0 + (np.arange(rows * scale) + 0.5) * res / scale
    gc = np.floor((xs - grid.origin[0]) / res).astype(np.int64)
    gr = np.floor((ys - grid.origin[1]) / res).astype(np.int64)
    state = grid.state()
    h, w = state.shape
    img = np.empty((rows * scale, cols * scale, 3), dtype=np.uint8)
    img[:] = _UNKNOWN_RGB
    rin = (gr >= 0) & (gr < h)
    cin = (gc >= 0) & (gc < w)
    sub = state[np.ix_(gr[rin], gc[cin])]
    block = img[np.ix_(np.nonzero(rin)[0], np.nonzero(cin)[0])]
    block[sub == 0] = _FREE_RGB
    block[sub == 100] = _OCC_RGB
    img[np.ix_(np.nonzero(rin)[0], np.nonzero(cin)[0])] = block

    pix = res / scale

    def to_px(xy: np.ndarray) -> np.ndarray:
        c = np.floor((xy[:, 0] - x0) / pix).astype(np.int64)
        r = np.floor((xy[:, 1] - y0) / pix).astype(np.int64)
        return np.stack((r, c), axis=-1)

    _plot_points(img, to_px(_polyline(run.true_path[:, :2], pix)), _TRUE_RGB, 1)
    _plot_points(img, to_px(_polyline(run.estimated_path[:, :2], pix)), _EST_RGB, 0)
    report = run.last
    pose = np.asarray(report.estimate.pose, dtype=np.float64)
    pts = report.scan.points()
    if pts.size:
        c, s = math.cos(pose[2]), math.sin(pose[2])
        world_pts = np.column_stack(
            (pose[0] + c * pts[:, 0] - s * pts[:, 1], pose[1] + s * pts[:, 0] + c * pts[:, 1])
        )
        _plot_points(img, to_px(world_pts), _SCAN_RGB, max(1, scale // 3))
    return np.ascontiguousarray(img[::-1])


def register() -> None:
    """Register :data:`ENV_ID` (idempotent) with a 5,000-step ``TimeLimit`` (Table 1)."""
    if ENV_ID not in gym.registry:
        gym.register(
            id=ENV_ID,
            entry_point="pulslam.env:ExplorationEnv",
            max_episode_steps=PulslamConfig().env.max_episode_steps,
        )


register()
