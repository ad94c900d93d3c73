"""Batched pursuit envs: ``N`` worlds stepped in one compiled call
(:func:`pursuit_env.step_kernels.step_batch`).

``pursuit_v0.vector_env(num_envs, role=None, **env_kwargs)`` builds them:

* ``role=None``: :class:`PursuitVectorEnv`, both agents, PettingZoo-parallel style with a
  batch axis: ``step({agent: (N, 3) actions})`` returns dicts keyed by agent of arrays
  ``(N, ...)``.
* ``role="chaser"`` / ``"runner"``: :class:`PursuitRoleVectorEnv`, a Gymnasium 1.x
  :class:`gymnasium.vector.VectorEnv` for that role against a built-in opponent (``"scripted"``
  and ``"random"`` batched; a planner level or agent objects: one agent per world, called in
  Python).  ``gymnasium.make_vec("pursuit_env/Chaser-v0", num_envs=N, **kwargs)`` (or
  ``Runner-v0``) builds it too, through the ids' vector entry point
  :func:`gym_vector_entry_point` (default opponent ``"naive"``, as ``gymnasium.make``).

Both are bit-identical to ``N`` independent envs (the worlds run the very kernel the single
env runs with one world):

* ``role=None`` world ``i`` equals ``pursuit_v0.parallel_env(**env_kwargs)`` reset with seed
  ``seeds[i]`` and, after each episode end, reset again without a seed (so it goes on drawing
  from that env's own Generator);
* a role env equals ``gymnasium.vector.SyncVectorEnv`` over ``SingleAgentEnv(role, opponent,
  **env_kwargs)`` with the same ``autoreset_mode`` and seeds.

**Seeding.** ``reset(seed=s)`` seeds world ``i`` with ``s + i``; ``reset(seed=[s0, s1, ...])``
gives each world its own (``None`` entries: fresh OS entropy); ``reset()`` continues every
world's Generator, as ``SyncVectorEnv`` does.

**Autoreset** (``metadata["autoreset_mode"]``, Gymnasium's contract,
https://farama.org/Vector-Autoreset-Mode): ``NEXT_STEP`` (default): the step after a world's
episode ended resets it, ignoring its action, and returns its first observation with reward 0
and terminated = truncated = False.  ``SAME_STEP``: the step that ends an episode returns the
next episode's first observation and infos; the final ones are in ``infos["final_obs"]``
(object array, ``None`` for the other worlds) and ``infos["final_info"]``, with masks
``infos["_final_obs"]`` / ``infos["_final_info"]``.  Autoresets take no options.

**Infos** are dicts of arrays with one row per world (role env: Gymnasium's layout, each key
``k`` with its mask ``_k``): ``position (N, 2)``, ``gaze``, ``step``, ``detected``,
``observed_other``, ``goal_index`` (the runner's goal as an index into ``city.landmark_names``;
``NO_GOAL`` = -1 for the chaser) and ``at_goal``, as in the single env.

**Bad actions** raise the single env's typed errors, naming the world
(``InvalidActionError: action of 'chaser_0' in env 3 contains NaN or inf``); the actions of
worlds that are being autoreset are ignored.  :func:`make_sb3_vec_env` adapts a role env to
Stable-Baselines3's ``VecEnv``.  Needs gymnasium >= 1.1 (``gymnasium.vector.AutoresetMode``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, TypeVar

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from pursuit_env.config import AGENTS, CHASER, NO_GOAL, RUNNER, EnvConfig
from pursuit_env.errors import (
    ConfigError,
    InvalidSeedError,
    SeedTypeError,
    StepOrderError,
    UnknownAgentError,
)
from pursuit_env.opponents import DEFAULT_OPPONENT, resolve_opponent
from pursuit_env.pcg64 import begin_episodes, state_of
from pursuit_env.reset import landmark_options
from pursuit_env.scripted import greedy_batch, greedy_memory, normalize_role
from pursuit_env.state import ACT_DIM, action_space, observation_space, state_rows
from pursuit_env.step_kernels import (
    BATCH_RESET,
    BATCH_SKIP,
    BATCH_STEP,
    BatchState,
    batch_state,
    step_batch,
    step_params,
)
from pursuit_env.step_workers import StepWorkers
from pursuit_env.step_workers import available as step_workers_available
from pursuit_env.threads import numba_threads, run_blocks, thread_count
from pursuit_env.validation import (
    check_seed,
    validate_action,
    validate_action_batch,
    validate_actions_batch,
)

__all__ = [
    "PursuitVectorEnv",
    "PursuitRoleVectorEnv",
    "make_sb3_vec_env",
    "vector_env",
    "gym_vector_entry_point",
]

# Fewer worlds than this per thread cost more in handing blocks to threads than the threads
# save; see results/README.md ("The batched env on two threads", "... on step workers").
MIN_WORLDS_PER_THREAD = 256
_UNIFORM_BLOCK = 16  # resets' uniforms drawn per Generator call (the same stream as one by one)


def _parse_mode(mode: str | AutoresetMode) -> AutoresetMode:
    try:
        m = mode if isinstance(mode, AutoresetMode) else AutoresetMode(mode)
    except ValueError:
        raise ConfigError(
            f"autoreset_mode must be NEXT_STEP or SAME_STEP ('NextStep' or 'SameStep'), "
            f"got {mode!r}"
        ) from None
    if m not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
        raise ConfigError(f"autoreset_mode must be NEXT_STEP or SAME_STEP, got {m}")
    return m


def _seed_list(seed: int | Sequence[int | None] | None, n: int) -> list[int | None]:
    """One seed per world, every entry checked before any world is seeded (so a rejected seed
    changes nothing): :class:`~pursuit_env.errors.SeedTypeError` or
    :class:`~pursuit_env.errors.InvalidSeedError`."""
    if seed is None:
        return [None] * n
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        return [check_seed(seed) + i for i in range(n)]  # type: ignore[operator]
    problem = SeedTypeError(
        f"reset(seed=...) must be None, an integer >= 0 or a list of {n} of them "
        f"(None or integers >= 0), got {seed!r}"
    )
    if isinstance(seed, (str, bytes, Mapping)):
        raise problem
    try:
        seeds = list(seed)  # type: ignore[arg-type]
    except TypeError:
        raise problem from None
    if len(seeds) != n:
        raise InvalidSeedError(f"reset(seed=[...]) needs one seed per env ({n}), got {len(seeds)}")
    return [check_seed(s, f"seed[{i}]") for i, s in enumerate(seeds)]


def _known_agent(agent: str) -> str:
    if agent not in AGENTS:
        raise UnknownAgentError(f"unknown agent {agent!r}; agents are {', '.join(AGENTS)}")
    return agent


class _Worlds:
    """The state arrays of ``N`` worlds (one :class:`~pursuit_env.step_kernels.BatchState`,
    its fields also attributes) and the compiled step over them."""

    def __init__(self, config: EnvConfig, n: int) -> None:
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ConfigError(f"num_envs must be an integer >= 1, got {n!r}")
        if config.render_mode is not None:
            raise ConfigError("the vector env does not render (render_mode must be None)")
        self.config = config
        self.n = n = int(n)
        self.params = step_params(config)
        self.state = batch_state(n)
        (
            self.pos, self.gaze, self.goal, self.goal_index, self.t, self.detected,
            self.at_goal, self.obs, self.rew, self.term, self.trunc, self.sees,
        ) = self.state  # fmt: skip
        self.no_fix = np.full((n, 3), -1, dtype=np.int64)
        self.workers: StepWorkers | None = None

    def run(self, mode: np.ndarray, u: np.ndarray, fixed: np.ndarray, act: np.ndarray) -> None:
        """One compiled step of every world: with more than one of numba's threads and more
        than ``MIN_WORLDS_PER_THREAD`` worlds, on the env's step workers and the caller's
        thread, in chunks that each takes as it frees up
        (:class:`~pursuit_env.step_workers.StepWorkers`); where the platform has none, in equal
        contiguous blocks of at least ``MIN_WORLDS_PER_THREAD`` worlds, one per thread
        (:func:`~pursuit_env.threads.run_blocks`).  Each world's rows depend on its own rows
        only, so the result does not depend on the thread count."""
        s, params, ca = self.state, self.params, self.config.arrays
        threads = thread_count()
        block = max(MIN_WORLDS_PER_THREAD, -(-self.n // threads))
        if threads > 1 and self.n > block and step_workers_available():
            w = self.workers
            if w is None or w.threads != threads:
                self.close()
                w = self.workers = StepWorkers(s, params, ca, threads)
            w.run(mode, u, fixed, act)
            return

        def work(lo: int, hi: int) -> None:
            rows = BatchState(*(f[lo:hi] for f in s))
            step_batch(mode[lo:hi], u[lo:hi], fixed[lo:hi], act[lo:hi], rows, params, ca)

        run_blocks(work, self.n, block)

    def close(self) -> None:
        """Stop the worker threads, if any (a later step starts new ones)."""
        if self.workers is not None:
            self.workers.close()
            self.workers = None

    def states(self) -> np.ndarray:
        """The ``(N, 10)`` float32 states (rows of the single env's ``state()``)."""
        return state_rows(self.pos, self.gaze, self.goal, self.t, self.detected)

    def infos(self, agent: str, rows: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Infos of ``agent`` (arrays; only ``rows`` when given)."""
        sel: Any = slice(None) if rows is None else rows
        i = 0 if agent == CHASER else 1
        out = {
            "position": self.pos[sel, i].copy(),
            "gaze": self.gaze[sel, i].copy(),
            "step": self.t[sel].copy(),
            "detected": self.detected[sel].copy(),
            "observed_other": (
                self.sees[sel].copy()
                if i == 0
                else np.full(self.t[sel].shape, self.config.runner_observes_chaser)
            ),
        }
        if i == 1:
            out["goal_index"] = self.goal_index[sel].copy()
            out["at_goal"] = self.at_goal[sel].copy()
        else:  # the single env gives both agents the same keys; the chaser has no goal
            out["goal_index"] = np.full(self.t[sel].shape, NO_GOAL, dtype=np.int64)
            out["at_goal"] = np.zeros(self.t[sel].shape, dtype=np.bool_)
        return out


class _UniformStreams:
    """One seeded Generator per world; ``take(rows)`` returns the next three uniforms of each
    (``rng.random(3)``, as ``sample_initial_state`` draws them), buffered in blocks."""

    def __init__(self, n: int) -> None:
        self.gens: list[np.random.Generator | None] = [None] * n
        self.seeds: list[int | None] = [None] * n
        self.buf = np.zeros((n, _UNIFORM_BLOCK, 3))
        self.cur = np.full(n, _UNIFORM_BLOCK, dtype=np.int64)

    def seed(self, seeds: list[int | None]) -> None:
        for i, s in enumerate(seeds):
            if s is not None or self.gens[i] is None:
                self.gens[i], self.seeds[i] = seeding.np_random(s)
                self.cur[i] = _UNIFORM_BLOCK  # discard what was drawn from the old stream

    def take(self, rows: np.ndarray) -> np.ndarray:
        u = np.zeros((len(self.gens), 3))
        idx = np.flatnonzero(rows)
        for i in idx[self.cur[idx] >= _UNIFORM_BLOCK]:
            g = self.gens[i]
            assert g is not None
            self.buf[i] = g.random((_UNIFORM_BLOCK, 3))
            self.cur[i] = 0
        u[idx] = self.buf[idx, self.cur[idx]]
        self.cur[idx] += 1
        return u


def _resetting(mode: AutoresetMode, ended: np.ndarray) -> np.ndarray:
    """The worlds a step resets instead of stepping (their actions are ignored): under
    ``NEXT_STEP`` those whose episode ended on the last step (``ended``), under ``SAME_STEP``
    none (they were reset on that step)."""
    if mode == AutoresetMode.NEXT_STEP:
        return ended
    return np.zeros(ended.shape, dtype=np.bool_)


_Final = TypeVar("_Final")


def _step_with_autoreset(
    w: _Worlds,
    mode: AutoresetMode,
    resetting: np.ndarray,
    act: np.ndarray,
    new_episodes: Callable[[np.ndarray], np.ndarray],
    final: Callable[[np.ndarray], _Final],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, _Final | None]:
    """One step of both vector envs, with Gymnasium's autoreset: the worlds in ``resetting``
    (see :func:`_resetting`) start a new episode, the others step with the validated actions
    ``act (N, 2, 3)``.  Under ``SAME_STEP`` the worlds whose episode ends in this step then
    start the next one at once, after ``final(done)`` has taken what the env reports of the
    ended episodes (its final observations and infos).  ``new_episodes(rows)`` returns the
    reset uniforms ``(N, 3)`` of the worlds in ``rows`` (and begins whatever else a new
    episode has, e.g. the opponents').

    Returns copies of this step's rewards ``(N, 2)``, terminated and truncated, the ended
    worlds ``done`` (the next step's ``ended``) and ``final``'s value (None when it was not
    called).  The worlds' reward and flag arrays keep this step's values.
    """
    u = new_episodes(resetting) if resetting.any() else np.zeros((w.n, 3))
    w.run(np.where(resetting, BATCH_RESET, BATCH_STEP).astype(np.int8), u, w.no_fix, act)
    rew, term, trunc = w.rew.copy(), w.term.copy(), w.trunc.copy()
    done = term | trunc
    ended: _Final | None = None
    if mode == AutoresetMode.SAME_STEP and done.any():
        ended = final(done)
        mode_ = np.where(done, BATCH_RESET, BATCH_SKIP).astype(np.int8)
        w.run(mode_, new_episodes(done), w.no_fix, act)
        w.rew[:], w.term[:], w.trunc[:] = rew, term, trunc
    return rew, term, trunc, done, ended


def _add_final(
    infos: dict[str, Any], final_obs: np.ndarray, final_info: Any, done: np.ndarray
) -> None:
    """Gymnasium's ``SAME_STEP`` keys: ``final_obs`` (an object array, the ended worlds' final
    observation rows, ``None`` elsewhere), ``final_info`` and their masks (``done``)."""
    fo = np.full(done.shape[0], None, dtype=object)
    for k in np.flatnonzero(done):
        fo[k] = final_obs[k]
    infos["final_obs"], infos["_final_obs"] = fo, done.copy()
    infos["final_info"], infos["_final_info"] = final_info, done.copy()


class PursuitVectorEnv:
    """Both agents of ``N`` pursuit worlds, batched (see the module docstring).

    ``reset(seed, options)`` -> ``(obs, infos)``; ``step(actions)`` -> ``(obs, rewards,
    terminations, truncations, infos)``, each a dict keyed by agent: observations ``(N, 14)``
    float32, rewards ``(N,)`` float64, flags ``(N,)`` bool, infos dicts of arrays.  ``options``
    of ``reset`` (landmark names) apply to every world.
    """

    def __init__(
        self,
        num_envs: int,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        **env_kwargs: Any,
    ) -> None:
        self.config = EnvConfig(**env_kwargs)
        self._w = _Worlds(self.config, num_envs)
        self.num_envs = self._w.n
        self.autoreset_mode = _parse_mode(autoreset_mode)
        self.metadata: dict[str, Any] = {
            "name": "pursuit_v0_vector",
            "autoreset_mode": self.autoreset_mode,
        }
        self.possible_agents = list(AGENTS)
        self.agents: list[str] = []
        single_obs = observation_space(self.config)
        single_act = action_space()
        self.single_observation_spaces = {a: single_obs for a in AGENTS}
        self.single_action_spaces = {a: single_act for a in AGENTS}
        self.observation_spaces = {a: batch_space(single_obs, self.num_envs) for a in AGENTS}
        self.action_spaces = {a: batch_space(single_act, self.num_envs) for a in AGENTS}
        self._streams = _UniformStreams(self.num_envs)
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)
        self._act = np.zeros((self.num_envs, 2, ACT_DIM))

    @property
    def city(self) -> Any:
        return self.config.resolved_city

    def observation_space(self, agent: str) -> gym.Space[Any]:
        return self.observation_spaces[_known_agent(agent)]

    def action_space(self, agent: str) -> gym.Space[Any]:
        return self.action_spaces[_known_agent(agent)]

    def _obs(self) -> dict[str, np.ndarray]:
        return {CHASER: self._w.obs[:, 0].copy(), RUNNER: self._w.obs[:, 1].copy()}

    def _infos(self) -> dict[str, dict[str, Any]]:
        return {a: dict(self._w.infos(a)) for a in AGENTS}

    def reset(
        self,
        seed: int | Sequence[int | None] | None = None,
        options: Mapping[str, Any] | None = None,
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, np.ndarray]]]:
        n = self.num_envs
        fixed = np.tile(landmark_options(self.city, options), (n, 1))  # may reject
        self._streams.seed(_seed_list(seed, n))
        mode = np.full(n, BATCH_RESET, dtype=np.int8)
        self._w.run(mode, self._streams.take(np.ones(n, dtype=np.bool_)), fixed, self._act)
        self._autoreset[:] = False
        self.agents = list(AGENTS)
        return self._obs(), self._infos()

    def step(
        self, actions: Mapping[str, Any]
    ) -> tuple[
        dict[str, np.ndarray],
        dict[str, np.ndarray],
        dict[str, np.ndarray],
        dict[str, np.ndarray],
        dict[str, Any],
    ]:
        if not self.agents:
            raise StepOrderError("step() called before reset(); call reset() first")
        resetting = _resetting(self.autoreset_mode, self._autoreset)
        act = validate_actions_batch(actions, self.num_envs, ~resetting, AGENTS)
        rew, term, trunc, done, final = _step_with_autoreset(
            self._w,
            self.autoreset_mode,
            resetting,
            act,
            self._streams.take,
            lambda done: (self._obs(), self._infos()),
        )
        rewards = {CHASER: rew[:, 0].copy(), RUNNER: rew[:, 1].copy()}
        terms = {a: term.copy() for a in AGENTS}
        truncs = {a: trunc.copy() for a in AGENTS}
        infos = self._infos()
        if final is not None:
            final_obs, final_info = final
            for a in AGENTS:
                _add_final(infos[a], final_obs[a], final_info[a], done)
        self._autoreset = done
        return self._obs(), rewards, terms, truncs, infos

    def state(self) -> np.ndarray:
        """The ``(N, 10)`` float32 states (rows of the single env's ``state()``)."""
        return self._w.states()

    def close(self) -> None:
        self._w.close()


class _Opponent:
    """The opponent of a :class:`PursuitRoleVectorEnv` in its ``N`` worlds: ``"scripted"``
    (the greedy rule, batched and compiled), ``"random"`` (uniform actions drawn per episode)
    or ``"agents"`` (one agent object per world, acting in Python)."""

    def __init__(
        self, opponent: Any, options: Mapping[str, Any] | None, role: str, config: EnvConfig, n: int
    ) -> None:
        self.config = config
        self.n = n
        self.learner_is_chaser = role == "chaser"
        other_role = "runner" if self.learner_is_chaser else "chaser"
        self.kind = opponent if opponent in ("scripted", "random") else "agents"
        self.name = opponent if isinstance(opponent, str) else None
        self.agents: list[Any] = []
        if self.kind == "agents":
            city = config.resolved_city
            if isinstance(opponent, str) or opponent is None:
                self.agents = [
                    resolve_opponent(
                        opponent, other_role, city, config.speed, config.max_cycles, options
                    )
                    for _ in range(n)
                ]
            elif callable(opponent) and not hasattr(opponent, "act"):
                self.agents = [resolve_opponent(opponent(i), other_role, city) for i in range(n)]
            else:
                raise TypeError(
                    "opponent must be 'scripted', 'random', a planner level name or a "
                    f"factory(i) -> agent (one agent per world), got {opponent!r}"
                )
        # agents that share nothing act in parallel, world by world (:meth:`_act`); one object
        # handed to several worlds never does
        self.parallel = (
            bool(self.agents)
            and len({id(a) for a in self.agents}) == len(self.agents)
            and all(getattr(a, "parallel_safe", False) is True for a in self.agents)
        )
        x0, y0, x1, y1 = config.resolved_city.bounds
        self.centre = (0.5 * (x0 + x1), 0.5 * (y0 + y1))  # as resolve_opponent's GreedyAgent
        self.fov = math.radians(45.0)  # GreedyAgent's default sweep
        self.greedy = greedy_memory(n)  # the scripted opponent's per-world memory
        self.rand_acts = np.zeros((n, config.max_cycles, ACT_DIM))

    @property
    def seeds_used(self) -> bool:
        """Whether :meth:`begin_world` does anything with its seed (the batched scripted
        opponent has no randomness)."""
        return self.kind in ("random", "agents")

    def begin_world(self, i: int, seed: int) -> None:
        """A new episode in world ``i``, the opponent seeded with ``seed``."""
        if self.kind == "random":
            space = action_space()
            draws = np.random.default_rng(seed).uniform(
                space.low, space.high, size=(self.config.max_cycles, ACT_DIM)
            )
            self.rand_acts[i] = draws.astype(space.dtype)
        elif self.kind == "agents":
            self.agents[i].reset(seed)

    def begin_rows(self, rows: np.ndarray) -> None:
        """After :meth:`begin_world` for every world of ``rows``: the batched memory's reset."""
        if self.kind == "scripted":
            self.greedy.has_last[rows] = False
            self.greedy.last_gaze[rows] = 0.0

    def actions(
        self, t: np.ndarray, obs: np.ndarray, rows: np.ndarray, infos: Any, other: str
    ) -> np.ndarray:
        """``(N, 3)`` float64 actions of the worlds in ``rows`` (others zero) at steps ``t``
        from the opponent's observations ``obs``; ``infos(rows)`` gives the single env's info
        dicts for agents acting in Python."""
        if self.kind == "random":
            return self.rand_acts[np.arange(self.n), np.minimum(t, self.config.max_cycles - 1)]
        if self.kind == "scripted":
            out = np.zeros((self.n, ACT_DIM), dtype=np.float32)
            greedy_batch(
                np.ascontiguousarray(obs), rows, self.learner_is_chaser, self.config.speed,
                self.centre[0], self.centre[1], self.fov, self.greedy, out,
            )  # fmt: skip
            return out.astype(np.float64)
        out64 = np.zeros((self.n, ACT_DIM))
        got = infos(rows)
        worlds = np.flatnonzero(rows).tolist()
        for i, action in zip(worlds, self._act(worlds, obs, got), strict=True):
            out64[i] = validate_action(other, action)
        return out64

    def _act(self, worlds: list[int], obs: np.ndarray, got: Any) -> list[Any]:
        """The agents' actions in ``worlds``, in order. Agents that are all ``parallel_safe``
        act on :func:`~pursuit_env.threads.thread_count` threads, a world at a time each, and
        each agent on one numba thread: one world's Python runs while another's compiled
        plans do. An agent's action depends on its own seed and inputs only, so the actions
        are the same as one by one; the first world's error (in world order) is raised after
        every world has acted."""
        if not self.parallel or len(worlds) < 2 or thread_count() < 2:
            return [self.agents[i].act(obs[i].copy(), got[i]) for i in worlds]
        results: list[Any] = [None] * len(worlds)
        errors: list[BaseException | None] = [None] * len(worlds)

        def work(lo: int, hi: int) -> None:
            with numba_threads(1):
                for j in range(lo, hi):
                    i = worlds[j]
                    try:
                        results[j] = self.agents[i].act(obs[i].copy(), got[i])
                    except Exception as exc:  # raised below, in world order
                        errors[j] = exc

        run_blocks(work, len(worlds), 1)
        for exc in errors:
            if exc is not None:
                raise exc
        return results

    def close(self) -> None:
        for a in self.agents:
            close = getattr(a, "close", None)
            if callable(close):
                close()


class PursuitRoleVectorEnv(gym.vector.VectorEnv):  # type: ignore[misc]
    """One role of ``N`` pursuit worlds against a built-in opponent, a Gymnasium ``VectorEnv``.

    World ``i`` behaves exactly as ``SingleAgentEnv(role, opponent, **env_kwargs)`` in a
    ``SyncVectorEnv`` (same seeds, same autoreset mode): every episode draws the world's and the
    opponent's seeds from the world's ``np_random``.  ``opponent``: ``"scripted"`` (the
    :class:`~pursuit_env.scripted.GreedyAgent` rule, batched), ``"random"`` (uniform actions
    from a Generator seeded per episode, as :class:`~pursuit_env.scripted.RandomAgent`), a
    planner level name (one planner per world, resolved as by
    :func:`~pursuit_env.opponents.resolve_opponent`), or a callable ``factory(i)`` returning
    world ``i``'s agent; planner opponents and agent objects act in Python, one call per world.
    Agents whose ``parallel_safe`` attribute is True (:class:`~pursuit_env.agent.Agent`: they
    share no mutable state) act on all of numba's threads, a world at a time each, with the
    same actions as one by one.
    """

    def __init__(
        self,
        num_envs: int,
        role: str = "chaser",
        opponent: Any = "scripted",
        opponent_options: Mapping[str, Any] | None = None,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        **env_kwargs: Any,
    ) -> None:
        self.config = EnvConfig(**env_kwargs)
        self._w = _Worlds(self.config, num_envs)
        self.num_envs = self._w.n
        self.role = normalize_role(role)
        self.agent = CHASER if self.role == "chaser" else RUNNER
        self.other = RUNNER if self.role == "chaser" else CHASER
        self._li = 0 if self.role == "chaser" else 1
        self._oi = 1 - self._li
        self.autoreset_mode = _parse_mode(autoreset_mode)
        self.metadata = {"autoreset_mode": self.autoreset_mode, "render_modes": []}
        self.render_mode = None
        self.single_observation_space = observation_space(self.config)
        self.single_action_space = action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        # each world's Generator (SingleAgentEnv's np_random) as PCG64 states, drawn from in
        # compiled code (pursuit_env.pcg64); a world has none before its first seed or reset
        self._gens = np.zeros((self.num_envs, 4), dtype=np.uint64)
        self._has_gen = np.zeros(self.num_envs, dtype=np.bool_)
        self._opp_seeds = np.zeros(self.num_envs, dtype=np.int64)
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)
        self._started = False
        self._opp = _Opponent(opponent, opponent_options, self.role, self.config, self.num_envs)
        self.opponent_name = self._opp.name

    @property
    def city(self) -> Any:
        return self.config.resolved_city

    # -- per-episode seeding (SingleAgentEnv.reset, world by world) --------------------------
    def _begin_episodes(self, rows: np.ndarray) -> np.ndarray:
        """Draw the world and opponent seeds of a new episode for every world in ``rows``, as
        ``SingleAgentEnv.reset`` does (in one compiled call, :func:`pursuit_env.pcg64.
        begin_episodes`); returns the worlds' reset uniforms."""
        idx = np.flatnonzero(rows)
        for i in idx[~self._has_gen[idx]]:  # never seeded: OS entropy, as np_random's default
            self._set_generator(int(i), seeding.np_random()[0])
        u = np.zeros((self.num_envs, 3))
        begin_episodes(idx, self._gens, u, self._opp_seeds)
        if self._opp.seeds_used:
            for i in idx.tolist():
                self._opp.begin_world(i, int(self._opp_seeds[i]))
        self._opp.begin_rows(rows)
        return u

    def _set_generator(self, i: int, g: np.random.Generator) -> None:
        self._gens[i] = state_of(g)
        self._has_gen[i] = True

    def _opponent_actions(self, rows: np.ndarray) -> np.ndarray:
        return self._opp.actions(
            self._w.t,
            self._w.obs[:, self._oi],
            rows,
            lambda r: self._single_infos(self.other, r),
            self.other,
        )

    def _single_infos(self, agent: str, rows: np.ndarray) -> dict[int, dict[str, Any]]:
        """The single env's info dicts of ``agent`` (for opponents that act in Python)."""
        arrays = self._w.infos(agent)
        out = {}
        for i in np.flatnonzero(rows):
            d: dict[str, Any] = {
                "position": arrays["position"][i].copy(),
                "gaze": float(arrays["gaze"][i]),
                "step": int(arrays["step"][i]),
                "detected": bool(arrays["detected"][i]),
                "observed_other": bool(arrays["observed_other"][i]),
                "goal_index": int(arrays["goal_index"][i]),
                "at_goal": bool(arrays["at_goal"][i]),
            }
            out[int(i)] = d
        return out

    def _infos(self) -> dict[str, Any]:
        info: dict[str, Any] = self._w.infos(self.agent)
        for k in list(info):
            info[f"_{k}"] = np.ones(self.num_envs, dtype=np.bool_)
        return info

    # -- the Gymnasium API --------------------------------------------------------------------
    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: Mapping[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        n = self.num_envs
        fixed = np.tile(landmark_options(self.city, options), (n, 1))  # may reject
        for i, s in enumerate(_seed_list(seed, n)):
            if s is not None:
                self._set_generator(i, seeding.np_random(s)[0])
        rows = np.ones(n, dtype=np.bool_)
        u = self._begin_episodes(rows)
        self._w.run(np.full(n, BATCH_RESET, dtype=np.int8), u, fixed, np.zeros((n, 2, 3)))
        self._autoreset[:] = False
        self._started = True
        return self._w.obs[:, self._li].copy(), self._infos()

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._started:
            raise StepOrderError("step() called before reset(); call reset() first")
        w = self._w
        n = self.num_envs
        resetting = _resetting(self.autoreset_mode, self._autoreset)
        stepping = ~resetting
        learner = validate_action_batch(self.agent, actions, n, stepping)
        act = np.empty((n, 2, ACT_DIM))
        act[:, self._li] = learner
        act[:, self._oi] = self._opponent_actions(stepping)
        rew, term, trunc, done, final = _step_with_autoreset(
            w, self.autoreset_mode, resetting, act, self._begin_episodes, self._final
        )
        infos = self._infos()
        if final is not None:
            _add_final(infos, *final, done)
        self._autoreset = done
        return w.obs[:, self._li].copy(), rew[:, self._li].copy(), term, trunc, infos

    def _final(self, done: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        """The learner's final observations and infos of the worlds in ``done`` (the infos in
        ``SyncVectorEnv``'s layout: other rows zero, masks ``done``)."""
        final_obs = self._w.obs[:, self._li].copy()
        final_info = self._infos()
        for k in list(final_info):
            if k.startswith("_"):
                final_info[k] = done.copy()
            else:  # SyncVectorEnv leaves the other rows zero
                final_info[k][~done] = 0
        return final_obs, final_info

    @property
    def opponent_observations(self) -> np.ndarray:
        """The opponents' current observations ``(N, 14)``."""
        return self._w.obs[:, self._oi].copy()

    def close_extras(self, **kwargs: Any) -> None:
        self._opp.close()
        self._w.close()


_SB3_CLASS: list[type] = []


def make_sb3_vec_env(num_envs: int, role: str = "chaser", **kwargs: Any) -> Any:
    """A Stable-Baselines3 ``VecEnv`` (class ``SB3VecEnv``) over a
    :class:`PursuitRoleVectorEnv` of ``num_envs`` worlds of ``role`` (keywords as there; its
    autoreset mode is ``SAME_STEP``, as SB3 expects).  Needs SB3, imported on this call only.

    SB3's contract: ``reset()`` returns the observations (seeded by ``seed(s)``: world ``i``
    gets ``s + i``, as ``DummyVecEnv``), ``step_wait`` returns ``(obs, rewards, dones, infos)``
    with one info dict per world, holding ``terminal_observation``, ``TimeLimit.truncated`` and
    ``is_success`` (chaser: detection; runner: escape) at an episode's end.  ``get_attr``,
    ``set_attr`` and ``env_method`` act on the one batched env (the value repeated per
    requested world).
    """
    if not _SB3_CLASS:
        from stable_baselines3.common.vec_env import VecEnv

        _SB3_CLASS.append(type("SB3VecEnv", (_SB3Mixin, VecEnv), {}))
    return _SB3_CLASS[0](PursuitRoleVectorEnv(num_envs, role, autoreset_mode="SameStep", **kwargs))


class _SB3Mixin:
    def __init__(self, venv: PursuitRoleVectorEnv) -> None:
        self.venv = venv
        self._actions: np.ndarray | None = None
        super().__init__(  # type: ignore[call-arg]
            venv.num_envs, venv.single_observation_space, venv.single_action_space
        )

    def reset(self) -> np.ndarray:
        seeds = list(self._seeds)  # type: ignore[attr-defined]
        opts = self._options[0] if self._options else {}  # type: ignore[attr-defined]
        seed_arg = None if all(s is None for s in seeds) else seeds
        obs, _ = self.venv.reset(seed=seed_arg, options=opts or None)
        self.reset_infos: list[dict[str, Any]] = [{} for _ in range(self.venv.num_envs)]
        self._reset_seeds()  # type: ignore[attr-defined]
        self._reset_options()  # type: ignore[attr-defined]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        assert self._actions is not None, "step_async first"
        v = self.venv
        obs, rew, term, trunc, infos = v.step(self._actions)
        dones = term | trunc
        out: list[dict[str, Any]] = [{} for _ in range(v.num_envs)]
        if dones.any():
            final_obs = infos["final_obs"]
            detected = infos["final_info"]["detected"]
            for k in np.flatnonzero(dones):
                out[k] = {
                    "terminal_observation": final_obs[k],
                    "TimeLimit.truncated": bool(trunc[k] and not term[k]),
                    "is_success": bool(detected[k]) == (v.role == "chaser"),
                }
        return obs, rew.astype(np.float32), dones, out

    def close(self) -> None:
        self.venv.close()

    def _indices(self, indices: Any) -> list[int]:
        return list(self._get_indices(indices))  # type: ignore[attr-defined]

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        value = getattr(self.venv, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any
    ) -> list[Any]:
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> list[None]:
        return [None for _ in range(self.venv.num_envs)]


def vector_env(
    num_envs: int, role: str | None = None, **kwargs: Any
) -> PursuitVectorEnv | PursuitRoleVectorEnv:
    """``role=None``: :class:`PursuitVectorEnv` (both agents); ``"chaser"``/``"runner"``:
    :class:`PursuitRoleVectorEnv` (``opponent=``, ``opponent_options=``,
    ``autoreset_mode=`` and the env's options as keywords)."""
    if role is None:
        return PursuitVectorEnv(num_envs, **kwargs)
    return PursuitRoleVectorEnv(num_envs, role, **kwargs)


def gym_vector_entry_point(
    num_envs: int = 1,
    role: str = "chaser",
    opponent: Any = None,
    max_episode_steps: int | None = None,
    render_mode: str | None = None,
    **kwargs: Any,
) -> PursuitRoleVectorEnv:
    """The ``vector_entry_point`` of the Gym ids ``pursuit_env/Chaser-v0`` and ``Runner-v0``.

    ``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point", **kwargs)``
    (also its default mode for these ids) calls it with ``role`` from the id's spec and the
    keywords; it returns a :class:`PursuitRoleVectorEnv` of ``N`` worlds, equal to
    ``make_vec(..., vectorization_mode="sync")`` with the same keywords and seeds.  As in
    ``gymnasium.make(id)``, ``opponent=None`` is the default opponent (``"naive"``; the
    batched class's own default is ``"scripted"``).  The autoreset mode is a keyword here
    (``autoreset_mode="SameStep"``), where sync/async take it in ``vector_kwargs``.  The
    batched env does not render and has no ``max_episode_steps`` (the env's ``max_cycles``
    ends episodes): both raise :class:`~pursuit_env.errors.ConfigError`.
    """
    if render_mode is not None:
        raise ConfigError(
            f"the batched vector env does not render (render_mode={render_mode!r}); use "
            "gymnasium.make_vec(..., vectorization_mode='sync') for rendering sub-envs"
        )
    if max_episode_steps is not None:
        raise ConfigError(
            "the batched vector env has no max_episode_steps; pass max_cycles= (the env's "
            "episode length) instead"
        )
    if opponent is None:
        opponent = DEFAULT_OPPONENT
    return PursuitRoleVectorEnv(num_envs, role, opponent=opponent, **kwargs)
