"""``pursuit_v0``: a chaser and a runner in a polygonal city, PettingZoo parallel API.

Module convention of PettingZoo::

    from pursuit_env import pursuit_v0
    env = pursuit_v0.parallel_env()      # ParallelEnv (native)
    aec = pursuit_v0.env()               # AEC, through pettingzoo's parallel_to_aec
    cls = pursuit_v0.raw_env             # the ParallelEnv class
    venv = pursuit_v0.vector_env(1024)   # N worlds in one compiled step (pursuit_env.vector)

The specification is the docstring of :class:`PursuitParallelEnv`.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import logger, spaces
from gymnasium.utils import seeding
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec_wrapper
from pettingzoo.utils.wrappers import OrderEnforcingWrapper

from pursuit_env import render
from pursuit_env.city import City
from pursuit_env.config import (
    AGENTS,
    CHASER,
    DEFAULT_FOV_DEG,
    DEFAULT_MAX_CYCLES,
    DEFAULT_ORACLE_RANGE,
    DEFAULT_SPEED,
    NO_GOAL,
    RUNNER,
    EnvConfig,
)
from pursuit_env.errors import ConfigError, StepOrderError, UnknownAgentError
from pursuit_env.render import Overlay
from pursuit_env.reset import sample_initial_state
from pursuit_env.state import WorldState, action_space, observation_space, state_space, state_vector
from pursuit_env.step import observations, transition_with_observations
from pursuit_env.validation import check_seed, validate_action, validate_actions

__all__ = [
    "NO_GOAL",
    "PursuitParallelEnv",
    "PursuitAECEnv",
    "raw_env",
    "parallel_env",
    "env",
    "vector_env",
]

MIN_RENDER_SIZE = 16  # the smallest frame render.draw_frame draws, pixels


def _check_render_size(render_size: Any) -> int:
    """``int(render_size)`` if that is at least :data:`MIN_RENDER_SIZE`, else ConfigError."""
    try:
        size = int(render_size)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(
            f"render_size must be an integer >= {MIN_RENDER_SIZE}, got {render_size!r}"
        ) from None
    if size < MIN_RENDER_SIZE:
        raise ConfigError(f"render_size must be >= {MIN_RENDER_SIZE} pixels, got {render_size!r}")
    return size


def _space_of(spaces_by_agent: Mapping[str, spaces.Box], agent: str) -> spaces.Box:
    """``spaces_by_agent[agent]``; UnknownAgentError for a name that is no agent's."""
    try:
        return spaces_by_agent[agent]
    except (KeyError, TypeError):  # TypeError: an unhashable name
        raise UnknownAgentError(
            f"unknown agent {agent!r}; agents are {', '.join(AGENTS)}"
        ) from None


def _episode_rng(seed: Any, env: PursuitParallelEnv) -> tuple[np.random.Generator, int | None]:
    """The Generator (and its seed) a reset draws from: a fresh one from ``seed`` (checked:
    typed errors, numpy integers accepted), else with ``seed=None`` the env's own."""
    seed = check_seed(seed)
    if seed is not None:
        return seeding.np_random(seed)
    return env.np_random, env._np_random_seed


def _agent_infos(
    world: WorldState, chaser_sees: bool, runner_sees: bool, goal_index: Mapping[str, int]
) -> dict[str, dict[str, Any]]:
    """The infos of both agents (the env's docstring, "Infos"): fresh dicts for ``world``, the
    runner's goal indexed by ``goal_index`` (landmark name -> index)."""
    pos = world.positions
    gc, gr = world.gaze.tolist()
    return {
        CHASER: {
            "position": pos[0].copy(),
            "gaze": gc,
            "step": world.t,
            "detected": world.detected,
            "observed_other": chaser_sees,
            "goal_index": NO_GOAL,
            "at_goal": False,
        },
        RUNNER: {
            "position": pos[1].copy(),
            "gaze": gr,
            "step": world.t,
            "detected": world.detected,
            "observed_other": runner_sees,
            "goal_index": goal_index[world.goal_name],
            "at_goal": world.at_goal,
        },
    }


def _render_wanted(mode: str | None, render_mode: str | None) -> bool:
    """Check a ``render(mode)`` call on an env built with ``render_mode``: ConfigError for
    another mode; False, with Gymnasium's warning, when the env renders nothing."""
    if mode is not None and mode != render_mode:
        raise ConfigError(
            f"render({mode!r}) on an env built with render_mode={render_mode!r}; "
            "the render mode is fixed at construction"
        )
    if render_mode is None:
        logger.warn(
            "render() called with render_mode=None; pass render_mode='rgb_array' or 'human'"
        )
        return False
    return True


class _Screen:
    """The env's rendering glue: the agents' trails and the overlays of the episode, and the
    window of ``"human"`` mode (off-screen when headless), opened on first use and never
    pickled."""

    def __init__(self, offscreen: bool) -> None:
        self.offscreen = offscreen
        self.trails: tuple[list[tuple[float, float]], list[tuple[float, float]]] = ([], [])
        self.overlays: dict[str, Overlay] = {}
        self.window: render.HumanWindow | render.OffscreenWindow | None = None

    def start(self, world: WorldState) -> None:
        """A new episode: trails from ``world``'s positions, no overlays."""
        (cx, cy), (rx, ry) = world.positions.tolist()
        self.trails = ([(cx, cy)], [(rx, ry)])
        self.overlays = {}

    def record(self, world: WorldState) -> None:
        """Extend the trails by ``world``'s positions."""
        (cx, cy), (rx, ry) = world.positions.tolist()
        self.trails[0].append((cx, cy))
        self.trails[1].append((rx, ry))

    def set_overlay(self, key: str, overlay: Overlay | None) -> None:
        if not isinstance(key, str):
            raise TypeError(f"overlay key must be a str, got {key!r}")
        if overlay is None:
            self.overlays.pop(key, None)
        elif isinstance(overlay, Overlay):
            self.overlays[key] = overlay
        else:
            raise TypeError(
                f"overlay must be a pursuit_env.render.Overlay or None, got {overlay!r}"
            )

    def frame_args(
        self, city: City, world: WorldState, cfg: EnvConfig, size: int
    ) -> dict[str, Any]:
        """The arguments of :func:`render.draw_frame` for ``world``'s frame."""
        status = "\nDETECTED" if world.detected else ("\nrunner at goal" if world.at_goal else "")
        return {
            "city": city,
            "state": world,
            "fov_deg": cfg.fov_deg,
            "view_range": cfg.view_range,
            "trails": (np.array(self.trails[0]), np.array(self.trails[1])),
            "overlays": self.overlays,
            "size": size,
            "caption": f"t = {world.t}/{cfg.max_cycles}{status}",
        }

    def open(self, fps: int) -> render.HumanWindow | render.OffscreenWindow:
        """The window of ``"human"`` mode, opened now if it is not yet."""
        if self.window is None:
            window = render.OffscreenWindow if self.offscreen else render.HumanWindow
            self.window = window(fps=fps)
        return self.window

    def close(self) -> None:
        if self.window is not None:
            self.window.close()
            self.window = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["window"] = None  # matplotlib figures do not pickle
        return state


class PursuitParallelEnv(ParallelEnv):  # type: ignore[misc]
    r"""A chaser hunts a runner through a city; it sees only inside an occluded view cone.

    After Seaman, van de Meent & Wingate (2018), "Nested Reasoning About Autonomous Agents
    Using Probabilistic Programs".  Positions are map coordinates (Bremen: the unit square,
    y up); angles are radians, 0 along +x, counter-clockwise.

    ## Agents

    ``"chaser_0"`` and ``"runner_0"``; both act every step and both finish together.

    ## Action space (both agents)

    ``Box(-1, 1, (3,), float32)``.  Any real numeric dtype is accepted and converted.

    | index | name   | meaning                                                               |
    |-------|--------|-----------------------------------------------------------------------|
    | 0     | ``vx`` | velocity x as a fraction of ``speed``                                 |
    | 1     | ``vy`` | velocity y as a fraction of ``speed``                                 |
    | 2     | gaze   | chaser's gaze angle / pi (angle = pi * gaze); ignored for the runner  |

    A velocity of norm > 1 (the box corners) is rescaled to norm 1: the longest step is
    ``speed``.  **Movement rule**: an agent at ``p`` moves to ``p + speed * v``.  If that
    straight segment would leave the bounds it is cut at the border; if it would pass strictly
    inside a building (touching a wall or corner is allowed) the agent moves the largest free
    fraction of it, stopping :data:`~pursuit_env.config.WALL_BACKOFF` (1e-9) short of the wall
    (no sliding).  So no agent ever ends inside a building or crosses one.  The runner does not
    move once within :data:`~pursuit_env.config.GOAL_RADIUS` (1e-6) of its goal, and a move that
    ends within it lands exactly on the goal (so a planner path's last step lands on it).

    ## Observation space (both agents)

    ``Box(float32, (14,))``; the bounds of positions are the city bounds (widened to contain 0
    for the entries that are zero when masked), ``t`` is in ``[0, max_cycles]``, the rest in
    ``[-1, 1]`` or ``{0, 1}``.  Index constants: ``pursuit_env.state.OBS_*``.

    | index | constant                 | meaning                                            |
    |-------|--------------------------|----------------------------------------------------|
    | 0, 1  | ``OBS_X, OBS_Y``         | own position                                       |
    | 2, 3  | ``OBS_GAZE_COS/SIN``     | own gaze (chaser) / heading (runner), cos and sin  |
    | 4     | ``OBS_T``                | elapsed steps t (0 at reset, integer-valued)       |
    | 5     | ``OBS_ROLE``             | 0 chaser, 1 runner                                 |
    | 6, 7  | ``OBS_GOAL_X/Y``         | own goal (runner); 0 for the chaser                |
    | 8     | ``OBS_HAS_GOAL``         | 1 for the runner, 0 for the chaser                 |
    | 9     | ``OBS_OTHER_SEEN``       | 1 if the other agent is observed now               |
    | 10,11 | ``OBS_OTHER_X/Y``        | other agent's position (0 when not observed)       |
    | 12,13 | ``OBS_OTHER_GAZE_COS/SIN`` | other agent's gaze/heading (0 when not observed) |

    The chaser observes the runner only when it sees it (the detection test below), i.e. in
    the final observation of a detection; never at reset.  The runner observes the chaser at
    reset and every step iff ``runner_observes_chaser`` (the paper's worst case).  The runner's
    "gaze" is its heading: the direction of its last move (previous heading if it did not
    move; at reset it faces its goal).  At reset the chaser gazes toward the centre of the
    map's bounds.

    ## Detection, rewards, termination

    After both agents have moved and the chaser's gaze is set, the chaser **detects** the
    runner when :func:`pursuit_env.geometry.visible` holds: distance <= ``view_range``, angle
    to the gaze <= ``fov_deg / 2`` (edge included), and the segment between them passes
    strictly inside no building.

    | event                                   | chaser | runner          | done          |
    |-----------------------------------------|--------|-----------------|---------------|
    | detection                               | +1     | -1              | terminated    |
    | runner first reaches its goal           | 0      | ``goal_reward`` | no            |
    | ``t == max_cycles`` without detection   | 0      | 0               | truncated     |

    The episode goes on while the runner waits at its goal (it can still be detected there).
    ``terminated`` and ``truncated`` are never both True.  Done flags are plain ``bool``.

    ## Gaze rule

    ``chaser_gaze="action"``: the gaze is ``pi * action[2]``.  ``"oracle"`` (the original
    code's ground-truth rule, for reproducing the paper): gaze at the runner's true position
    when it is within ``oracle_range``, else along the chaser's own motion this step, keeping
    the previous gaze if the chaser did not move; the gaze action entry is then ignored.

    ## Options (constructor keywords)

    | option                     | default      | meaning                                       |
    |----------------------------|--------------|-----------------------------------------------|
    | ``city``                   | ``"bremen"`` | bundled name, GeoJSON path or ``City``        |
    | ``max_cycles``             | 28           | episode length T (paper)                      |
    | ``speed``                  | 0.0583       | longest step (paper's code)                   |
    | ``fov_deg``                | 45.0         | full angle of the view cone (paper)           |
    | ``view_range``             | ``inf``      | detection distance (paper: unlimited)         |
    | ``runner_observes_chaser`` | True         | runner always knows the chaser's position     |
    | ``chaser_gaze``            | ``"action"`` | ``"action"`` or ``"oracle"``                  |
    | ``oracle_range``           | 0.4          | range of the oracle gaze rule                 |
    | ``goal_reward``            | 0.0          | runner's bonus on reaching its goal (paper: 0)|
    | ``detection``              | True         | False: sightings never end the episode, pay   |
    |                            |              | a reward or reach the chaser's observation    |
    |                            |              | (counterfactual full-length rollouts)         |
    | ``render_mode``            | None         | None, ``"rgb_array"`` or ``"human"``          |
    | ``render_size``            | 512          | longer side of rendered frames, pixels (>= 16)|

    Invalid values raise :class:`~pursuit_env.errors.ConfigError` (a ``ValueError``);
    ``max_cycles`` can also be assigned between episodes (PettingZoo's test does).

    ## Reset

    ``reset(seed=None, options=None)``; ``seed`` is None or an integer >= 0 (numpy integers
    too; else :class:`~pursuit_env.errors.InvalidSeedError`, also a ``gymnasium.error.Error``);
    ``options`` may name landmarks ``chaser_start``,
    ``runner_start``, ``runner_goal`` (an unknown name raises
    :class:`~pursuit_env.errors.InvalidOptionError` listing the valid ones; other keys are
    ignored).  Unnamed ones are drawn from the env's seeded ``np_random``: ``chaser_start``
    uniformly, ``runner_start`` other than it, ``runner_goal`` other than ``runner_start``.
    Overlays are cleared.

    ## State

    ``state()`` (float32, ``state_space``): chaser x, y, gaze cos, sin; runner x, y; runner
    goal x, y; t; detected flag (``pursuit_env.state.ST_*``).  ``env.unwrapped.world`` is the
    exact float64 :class:`~pursuit_env.state.WorldState` (for planning agents).

    ## Infos

    A fresh dict per agent and step: ``"position"`` (float64 (2,), own true position),
    ``"gaze"`` (float, own gaze/heading in radians), ``"step"`` (int t), ``"detected"`` (bool:
    the chaser detected the runner this step, which ends the episode), ``"observed_other"``
    (bool: the agent has the other in view; flag 9 of the observation, except that with
    ``detection=False`` a sighting is reported here but masked in the chaser's observation),
    ``"goal_index"`` (int: the runner's goal as an index into ``env.unwrapped.landmark_names``,
    the city's ``landmark_names``; :data:`NO_GOAL` (-1) for the chaser, which has none) and
    ``"at_goal"`` (bool: the runner is at its goal; always False for the chaser).  Both agents
    have the same keys, and every value is a bool, an int, a float or a float64 array, so
    multi-agent libraries that batch infos into tensors (one group for both agents included)
    accept them; landmark names live on the env, not in the infos.

    ## Attributes

    Those PettingZoo's own envs set: ``metadata`` (with ``"name"``), ``possible_agents``,
    ``agents``, ``num_agents``, ``max_num_agents``, ``agent_name_mapping`` (agent -> index in
    ``possible_agents``), the dicts ``observation_spaces`` and ``action_spaces`` (the same
    space objects the methods return), ``state_space``, ``render_mode`` and ``max_cycles``;
    also ``city``, ``landmark_names``, ``config`` and ``world``.  The AEC form
    (:func:`env`) exposes the same, through its wrappers.

    ## Bad input

    ``step`` raises before changing anything: :class:`~pursuit_env.errors.InvalidActionError`
    (ValueError: wrong shape, NaN/inf, outside the box, missing or unknown agent key),
    :class:`~pursuit_env.errors.ActionTypeError` (TypeError: non-numeric dtype) and
    :class:`~pursuit_env.errors.StepOrderError` (RuntimeError: before ``reset`` or after the
    episode ended, ``step({})`` included).

    ## Rendering

    ``"rgb_array"``: ``render()`` returns an ``H x W x 3`` uint8 frame (buildings, labelled
    landmarks, both agents with trails, the chaser's isovist, the runner's goal, overlays).
    ``"human"``: frames are shown in a matplotlib window at every reset/step and ``render()``,
    which returns None.  Without a display (headless: no ``DISPLAY``, a non-interactive
    matplotlib backend, or no matplotlib) they are drawn off-screen instead (into
    :class:`~pursuit_env.render.OffscreenWindow`, not shown), ``render()`` still returns None,
    and a :class:`~pursuit_env.render.HeadlessRenderWarning` says so once per process.
    Agents draw their beliefs with ``env.unwrapped.set_overlay(key, Overlay(...))``.
    """

    metadata: dict[str, Any] = {
        "name": "pursuit_v0",
        "render_modes": ["human", "rgb_array"],
        "render_fps": 4,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        city: City | str | os.PathLike[str] = "bremen",
        max_cycles: int = DEFAULT_MAX_CYCLES,
        speed: float = DEFAULT_SPEED,
        fov_deg: float = DEFAULT_FOV_DEG,
        view_range: float = math.inf,
        runner_observes_chaser: bool = True,
        chaser_gaze: str = "action",
        oracle_range: float = DEFAULT_ORACLE_RANGE,
        goal_reward: float = 0.0,
        detection: bool = True,
        render_mode: str | None = None,
        render_size: int = 512,
    ) -> None:
        self.config = EnvConfig(
            city=city,
            max_cycles=max_cycles,
            speed=speed,
            fov_deg=fov_deg,
            view_range=view_range,
            runner_observes_chaser=runner_observes_chaser,
            chaser_gaze=chaser_gaze,  # type: ignore[arg-type]
            oracle_range=oracle_range,
            goal_reward=goal_reward,
            detection=detection,
            render_mode=render_mode,
        )
        self.render_mode = render_mode
        self.render_size = _check_render_size(render_size)
        # headless "human" mode draws off-screen (and warns once per process)
        self._screen = _Screen(render_mode == "human" and not render.check_human_display())
        self.possible_agents = list(AGENTS)
        self.agents: list[str] = []
        self.agent_name_mapping = {a: i for i, a in enumerate(AGENTS)}
        self._goal_index = {n: i for i, n in enumerate(self.city.landmark_names)}
        self._action_space = action_space()
        self._build_spaces()
        self._np_random: np.random.Generator | None = None
        self._np_random_seed: int | None = None
        self._world: WorldState | None = None

    # -- spaces and attributes ---------------------------------------------------------------
    def _build_spaces(self) -> None:
        obs = observation_space(self.config)
        self.observation_spaces: dict[str, spaces.Box] = {a: obs for a in AGENTS}
        self.action_spaces: dict[str, spaces.Box] = {a: self._action_space for a in AGENTS}
        self.state_space = state_space(self.config)

    @property
    def city(self) -> City:
        """The map."""
        return self.config.resolved_city

    @property
    def landmark_names(self) -> tuple[str, ...]:
        """The city's landmark names; ``infos[runner]["goal_index"]`` indexes this tuple."""
        return self.city.landmark_names

    @property
    def max_cycles(self) -> int:
        """Episode length T; assignable between episodes (rebuilds the observation space)."""
        return self.config.max_cycles

    @max_cycles.setter
    def max_cycles(self, value: int) -> None:
        if self.agents:
            raise StepOrderError("max_cycles can only be changed between episodes")
        self.config = dataclasses.replace(self.config, max_cycles=value)  # validates
        self._build_spaces()

    @property
    def np_random(self) -> np.random.Generator:
        """The env's Generator (seeded by ``reset(seed)``; from OS entropy if never seeded)."""
        if self._np_random is None:
            self._np_random, self._np_random_seed = seeding.np_random()
        return self._np_random

    @property
    def world(self) -> WorldState:
        """The exact current :class:`~pursuit_env.state.WorldState` (after ``reset``)."""
        if self._world is None:
            raise StepOrderError("the env has no state before reset(); call reset() first")
        return self._world

    def observation_space(self, agent: str) -> spaces.Box:
        return _space_of(self.observation_spaces, agent)

    def action_space(self, agent: str) -> spaces.Box:
        return _space_of(self.action_spaces, agent)

    # -- reset / step ------------------------------------------------------------------------
    def reset(
        self, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        rng, rng_seed = _episode_rng(seed, self)  # may reject the seed
        world = sample_initial_state(self.config, rng, options)  # may reject options
        self._np_random, self._np_random_seed = rng, rng_seed
        self._world = world
        self.agents = list(AGENTS)
        self._screen.start(world)
        runner_sees = self.config.runner_observes_chaser
        obs_c, obs_r = observations(world, False, runner_sees)
        infos = _agent_infos(world, False, runner_sees, self._goal_index)
        if self.render_mode == "human":
            self._show()
        return {CHASER: obs_c, RUNNER: obs_r}, infos

    def step(
        self, actions: Mapping[str, Any]
    ) -> tuple[
        dict[str, np.ndarray],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        world = self._world
        if world is None:
            raise StepOrderError("step() called before reset(); call reset() first")
        if not self.agents:
            raise StepOrderError(
                "step() called after the episode ended (all agents are done); call reset()"
            )
        acts = validate_actions(actions, AGENTS)
        out, obs_c, obs_r = transition_with_observations(self.config, world, acts)
        new = out.state
        self._world = new
        self._screen.record(new)
        infos = _agent_infos(new, out.chaser_sees_runner, out.runner_sees_chaser, self._goal_index)
        term, trunc = out.terminated, out.truncated
        if term or trunc:
            self.agents = []
        if self.render_mode == "human":
            self._show()
        return (
            {CHASER: obs_c, RUNNER: obs_r},
            {CHASER: out.rewards[0], RUNNER: out.rewards[1]},
            {CHASER: term, RUNNER: term},
            {CHASER: trunc, RUNNER: trunc},
            infos,
        )

    def state(self) -> np.ndarray:
        return state_vector(self.world)

    # -- rendering ---------------------------------------------------------------------------
    def set_overlay(self, key: str, overlay: Overlay | None) -> None:
        """Draw ``overlay`` on top of every frame until replaced, removed (None) or reset."""
        self._screen.set_overlay(key, overlay)

    @property
    def overlays(self) -> dict[str, Overlay]:
        """A copy of the current overlays by key."""
        return dict(self._screen.overlays)

    def _frame_args(self) -> dict[str, Any]:
        """The arguments of :func:`render.draw_frame` for the current frame."""
        return self._screen.frame_args(self.city, self.world, self.config, self.render_size)

    def _frame(self) -> np.ndarray:
        return render.draw_frame(**self._frame_args())

    def frame_layout(self) -> render.FrameLayout:
        """Where the current frame (the one ``render()`` draws now) puts the landmarks, their
        letters, the caption and the legend (:func:`pursuit_env.render.frame_layout`)."""
        if self._world is None:
            raise StepOrderError("frame_layout() called before reset(); call reset() first")
        return render.frame_layout(**self._frame_args())

    def _show(self) -> None:
        self._screen.open(self.metadata["render_fps"]).show(self._frame())

    def render(self, mode: str | None = None) -> np.ndarray | None:
        """Render with the env's ``render_mode``.  ``mode`` is accepted for wrappers that pass
        one (RLlib's ``ParallelPettingZooEnv`` calls ``render(self.render_mode)``); a mode
        other than the env's ``render_mode`` is an error, since the mode is fixed at
        construction (Gymnasium's rule)."""
        if not _render_wanted(mode, self.render_mode):
            return None
        if self._world is None:
            raise StepOrderError("render() called before reset(); call reset() first")
        if self.render_mode == "rgb_array":
            return self._frame()
        self._show()
        return None

    def close(self) -> None:
        self._screen.close()

    def __str__(self) -> str:
        return "pursuit_v0"


raw_env = PursuitParallelEnv


def parallel_env(**kwargs: Any) -> PursuitParallelEnv:
    """The native parallel env; keywords as in :class:`PursuitParallelEnv`."""
    return PursuitParallelEnv(**kwargs)


class PursuitAECEnv(parallel_to_aec_wrapper):  # type: ignore[misc]
    """PettingZoo's ``parallel_to_aec_wrapper`` of :class:`PursuitParallelEnv` that also has
    the attributes PettingZoo's own AEC envs set, taken from the parallel env:
    ``observation_spaces`` and ``action_spaces`` (the base wrapper derives them with a
    deprecation warning), ``max_cycles``, ``agent_name_mapping``; and ``landmark_names``."""

    def __init__(self, parallel_env: PursuitParallelEnv) -> None:
        super().__init__(parallel_env)
        self.agent_name_mapping = dict(parallel_env.agent_name_mapping)

    @property
    def observation_spaces(self) -> dict[str, spaces.Box]:
        return dict(self.env.observation_spaces)

    @property
    def action_spaces(self) -> dict[str, spaces.Box]:
        return dict(self.env.action_spaces)

    @property
    def max_cycles(self) -> int:
        return int(self.env.max_cycles)

    @max_cycles.setter
    def max_cycles(self, value: int) -> None:
        self.env.max_cycles = value

    @property
    def landmark_names(self) -> tuple[str, ...]:
        return tuple(self.env.landmark_names)

    def step(self, action: Any) -> None:
        """As the base wrapper's, but each action is checked when it is given (a bad one raises
        InvalidActionError/ActionTypeError and is not stored, so it cannot block the next
        agent's step), and an action other than ``None`` for a done agent raises
        :class:`~pursuit_env.errors.StepOrderError` (leaving the env as it was)."""
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            if action is not None:
                raise StepOrderError(
                    f"{agent} is done (terminated or truncated): step(None) removes it; "
                    "call reset() to start a new episode"
                )
        else:
            validate_action(agent, action)
        super().step(action)

    def __str__(self) -> str:
        return str(self.env)


class PursuitOrderEnforcingWrapper(OrderEnforcingWrapper):  # type: ignore[misc]
    """PettingZoo's ``OrderEnforcingWrapper`` with the project's errors: ``step``, ``render``,
    ``observe``, ``state`` and ``agent_iter`` before ``reset`` raise
    :class:`~pursuit_env.errors.StepOrderError`; a rejected ``reset`` leaves the env as it was
    (not marked reset); ``max_cycles`` reads and assigns the env's (validated) episode length."""

    _has_reset: bool  # set by OrderEnforcingWrapper
    _has_updated: bool

    def _check_reset(self, what: str) -> None:
        if not self._has_reset:
            raise StepOrderError(f"{what} called before reset(); call reset() first")

    def step(self, action: Any) -> None:
        self._check_reset("step()")
        super().step(action)

    def render(self) -> Any:
        self._check_reset("render()")
        return super().render()

    def observe(self, agent: str) -> Any:
        self._check_reset("observe()")
        return super().observe(agent)

    def state(self) -> np.ndarray:
        self._check_reset("state()")
        return super().state()

    def agent_iter(self, max_iter: int = 2**63) -> Any:
        self._check_reset("agent_iter()")
        return super().agent_iter(max_iter)

    def reset(self, seed: int | None = None, options: Mapping[str, Any] | None = None) -> None:
        flags = self._has_reset, self._has_updated
        try:
            super().reset(seed=seed, options=options)
        except BaseException:
            self._has_reset, self._has_updated = flags  # not marked reset by a rejected call
            raise

    @property
    def max_cycles(self) -> int:
        return int(self.env.max_cycles)

    @max_cycles.setter
    def max_cycles(self, value: int) -> None:
        self.env.max_cycles = value

    def __str__(self) -> str:  # as OrderEnforcingWrapper's own: the env's name
        return str(self.env)


def env(**kwargs: Any) -> AECEnv:
    """The AEC version (chaser acts first, then runner): :class:`PursuitAECEnv` inside
    :class:`PursuitOrderEnforcingWrapper` (PettingZoo's ``OrderEnforcingWrapper``, as
    ``parallel_to_aec`` builds it, raising the project's errors)."""
    return PursuitOrderEnforcingWrapper(PursuitAECEnv(PursuitParallelEnv(**kwargs)))


def vector_env(num_envs: int, role: str | None = None, **kwargs: Any) -> Any:
    """``num_envs`` worlds stepped in one compiled call (see :mod:`pursuit_env.vector`):
    ``role=None`` both agents, arrays ``(num_envs, ...)`` per agent; ``role="chaser"`` or
    ``"runner"`` a Gymnasium ``VectorEnv`` against ``opponent=`` (``"scripted"``, ``"random"``,
    a planner level).  Other keywords: ``autoreset_mode``, ``opponent_options`` and the
    options of :class:`PursuitParallelEnv` (except rendering)."""
    from pursuit_env.vector import vector_env as make

    return make(num_envs, role, **kwargs)
