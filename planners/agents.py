"""Planning-as-inference agents that play ``pursuit_v0`` through its API: observation in,
action out.

``make_agent(role, level)`` builds every agent of the paper from one recursive model
(:mod:`planners.models`):

=========  =====  ===========  ==========================================================
role       level  paper name   decision
=========  =====  ===========  ==========================================================
chaser     0      naive        goal ~ Uniform(landmarks), follow one RRT path, new goal on
                               arrival; gaze along motion
chaser     k>=1   smart (1),   SMC over its own moves: ``K`` plans from its true position,
                  smartest (2) each weighted by ``L`` level-(k-1) runner samples; the move is
                               the next position of a particle drawn by its weight; gaze
                               at the belief (weighted runner samples)
runner     0      naive        one RRT path from its position to its goal, followed
runner     k>=1   smarter (1)  ``n_candidates`` RRT paths to its goal, each weighted
                               ``exp(-alpha T_vis)`` against an imagined level-(k-1) chaser
                               from the chaser's last observed position; follows one
                               drawn by weight (re-planning every ``replan_every`` steps)
=========  =====  ===========  ==========================================================

An agent keeps its clock and its beliefs from the observations it is given: ``act`` called
twice on the same observation returns the same action without drawing again.  Every random
draw comes from the agent's own ``numpy.random.Generator`` (seeded by ``reset(seed=...)``);
with ``workers > 1`` the chaser's particles are evaluated in a process pool in a fixed number
of chunks with deterministically spawned child seeds, so the episode is the same, bit for
bit, for any number of workers.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing as mp
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field, fields
from typing import Any, Literal

import numpy as np

from planners.inference import ess, log_mean_exp, multinomial_resample, normalized_weights
from planners.models import ChaserSamples, LandmarkPathBank, ModelConfig, PlanningModel, Situation
from planners.rrt import PathSampler, RRTConfig
from pursuit_env import core
from pursuit_env.city import City, load_city
from pursuit_env.geometry import visible

__all__ = ["AgentConfig", "PlannerAgent", "make_agent", "LEVEL_NAMES", "parse_level"]

Role = Literal["chaser", "runner"]

LEVEL_NAMES: dict[str, dict[str, int]] = {
    "chaser": {"naive": 0, "smart": 1, "smartest": 2},
    "runner": {"naive": 0, "smarter": 1, "smartest": 2},
}


def parse_level(role: str, level: int | str) -> int:
    """A level as an int: ``0, 1, 2, ...`` or a name (``naive``, ``smart``, ``smartest``,
    ``smarter``)."""
    if role not in LEVEL_NAMES:
        raise ValueError(f"role must be 'chaser' or 'runner', got {role!r}")
    if isinstance(level, (int, np.integer)) and not isinstance(level, bool):
        if level < 0:
            raise ValueError(f"level must be >= 0, got {level}")
        return int(level)
    if isinstance(level, str):
        if level.isdigit():
            return int(level)
        try:
            return LEVEL_NAMES[role][level]
        except KeyError:
            raise ValueError(
                f"unknown {role} level {level!r}; use an int >= 0 or one of "
                f"{', '.join(LEVEL_NAMES[role])}"
            ) from None
    raise TypeError(f"level must be an int or a name, got {type(level).__name__}")


@dataclass(frozen=True)
class AgentConfig:
    """Options of a planner agent (keyword options of :func:`make_agent`).

    Defaults follow the paper where it says (``K, L = 128, 16``, ``T = 28``, speed of the
    paper's code, range 0.4 inside the models) and are marked as our choice otherwise.
    """

    K: int = 128  # chaser particles (level >= 1)
    L: int = 16  # runner samples per chaser particle
    n_candidates: int = 64  # our choice: paths a level >= 1 runner weighs per (re)plan
    max_cycles: int = 28  # T, must match the env's max_cycles
    speed: float = 0.0583  # must match the env's speed
    alpha: float = 1.0  # not given in the paper; 1 per visible step
    fov_deg: float = 45.0  # isovist inside the models
    view_range: float = 0.4  # range inside the models (the paper's code)
    model_gaze: Literal["target", "motion"] = "target"
    inner_L: int = 4  # runner samples per imagined chaser of level >= 1 (depth >= 3)
    condition_undetected: bool = False
    distinct_runner_goal: bool = True
    runner_start: str | None = None  # a known runner start landmark for the chaser's model
    gaze: Literal["belief", "motion"] = "belief"  # the acting chaser's gaze rule
    replan_every: int | None = None  # runner level >= 1: None = plan once (paper's code)
    workers: int = 1
    n_chunks: int = 8  # fixed work split, independent of `workers` (determinism)
    rrt: RRTConfig | None = None
    rrt_backend: Literal["compiled", "ompl"] = "compiled"  # planners.rrt.PathSampler backend
    runner_path_bank: int | str | None = None  # opt-in: M paths per landmark pair, or an .npz
    bank_seed: int = 0

    def __post_init__(self) -> None:
        for name in ("K", "L", "n_candidates", "max_cycles", "inner_L", "workers", "n_chunks"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 1):
                raise ValueError(f"{name} must be an int >= 1, got {v!r}")
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise ValueError(f"speed must be finite and > 0, got {self.speed!r}")
        if self.gaze not in ("belief", "motion"):
            raise ValueError(f"gaze must be 'belief' or 'motion', got {self.gaze!r}")
        if self.replan_every is not None and not (
            isinstance(self.replan_every, int) and self.replan_every >= 1
        ):
            raise ValueError(f"replan_every must be None or an int >= 1, got {self.replan_every!r}")
        self.model_config()  # validates alpha, fov, range, model_gaze
        if self.rrt_backend not in ("compiled", "ompl"):
            raise ValueError(f"rrt_backend must be 'compiled' or 'ompl', got {self.rrt_backend!r}")
        bank = self.runner_path_bank
        if (
            bank is not None
            and not isinstance(bank, str)
            and not (isinstance(bank, int) and bank >= 1)
        ):
            raise ValueError(
                f"runner_path_bank must be None, an int >= 1 or a .npz path, got {bank!r}"
            )

    def model_config(self) -> ModelConfig:
        return ModelConfig(
            horizon=self.max_cycles,
            alpha=self.alpha,
            fov_deg=self.fov_deg,
            view_range=self.view_range,
            model_gaze=self.model_gaze,
            inner_L=self.inner_L,
            condition_undetected=self.condition_undetected,
            distinct_runner_goal=self.distinct_runner_goal,
        )

    def rrt_config(self) -> RRTConfig:
        return self.rrt if self.rrt is not None else RRTConfig(speed=self.speed)


# -- landmark path banks, built once per process ------------------------------------------------
_BANKS: dict[tuple[Any, ...], LandmarkPathBank] = {}


def get_path_bank(city: City, config: AgentConfig, sampler: PathSampler) -> LandmarkPathBank | None:
    """The runner path bank the config asks for (cached per process), or ``None``."""
    spec = config.runner_path_bank
    if spec is None:
        return None
    key: tuple[Any, ...]
    if isinstance(spec, str):
        key = ("file", os.path.abspath(spec))
        if key not in _BANKS:
            _BANKS[key] = LandmarkPathBank.load(spec)
    else:
        key = (
            city.name,
            city.bounds,
            len(city.buildings),
            repr(config.rrt_config()),
            config.rrt_backend,
            config.max_cycles,
            spec,
            config.bank_seed,
        )
        if key not in _BANKS:
            _BANKS[key] = LandmarkPathBank.build(
                city, sampler, config.max_cycles, spec, config.bank_seed
            )
    return _BANKS[key]


def ensure_path_bank_file(
    path: str | os.PathLike[str],
    city: str | City,
    horizon: int,
    size: int,
    seed: int = 0,
    speed: float = 0.0583,
    backend: Literal["compiled", "ompl"] = "compiled",
) -> str:
    """Build the landmark path bank once and save it (``.npz``) unless the file exists; the
    experiment scripts pass the file to every agent (``runner_path_bank=path``) so that worker
    processes load it instead of re-planning it."""
    path = os.fspath(path)
    if not os.path.exists(path):
        c = load_city(city)
        bank = LandmarkPathBank.build(
            c, PathSampler(c, RRTConfig(speed=speed), backend), horizon, size, seed
        )
        tmp = path + ".tmp.npz"
        bank.save(tmp)
        os.replace(tmp, path)
    return path


# -- process pool: one path sampler per worker process ----------------------------------------
_WORKER_MODEL: PlanningModel | None = None


def _init_worker(
    city: City,
    rrt: RRTConfig,
    model: ModelConfig,
    bank: LandmarkPathBank | None,
    backend: Literal["compiled", "ompl"] = "compiled",
) -> None:
    global _WORKER_MODEL
    _WORKER_MODEL = PlanningModel(city, PathSampler(city, rrt, backend), model, bank)


def _chaser_chunk(
    sit: Situation, level: int, n: int, L: int, seed: np.random.SeedSequence
) -> ChaserSamples:
    assert _WORKER_MODEL is not None, "worker not initialised"
    return _WORKER_MODEL.chaser(sit, level, n, L, np.random.default_rng(seed))


def _concat_chaser_samples(parts: list[ChaserSamples]) -> ChaserSamples:
    runners = None
    if parts[0].runners is not None:
        imagined = None
        if parts[0].runners.imagined_chasers is not None:
            imagined = np.concatenate([p.runners.imagined_chasers for p in parts])  # type: ignore[union-attr,misc]
        runners = type(parts[0].runners)(
            np.concatenate([p.runners.paths for p in parts]),  # type: ignore[union-attr]
            np.concatenate([p.runners.log_weights for p in parts]),  # type: ignore[union-attr]
            imagined,
        )
    vis = None
    if parts[0].visible_steps is not None:
        vis = np.concatenate([p.visible_steps for p in parts])  # type: ignore[misc]
    return ChaserSamples(
        np.concatenate([p.paths for p in parts]),
        np.concatenate([p.log_weights for p in parts]),
        runners,
        vis,
    )


def _chunk_sizes(n: int, n_chunks: int) -> list[int]:
    n_chunks = min(n, n_chunks)
    base, extra = divmod(n, n_chunks)
    return [base + (i < extra) for i in range(n_chunks)]


def belief_gaze(
    city: City,
    position: np.ndarray,
    targets: np.ndarray,
    log_w: np.ndarray,
    fov_deg: float,
    view_range: float,
    n_directions: int = 64,
) -> float | None:
    """The gaze that sees the most belief mass: among directions toward the heaviest samples
    and an even grid, the one whose cone (with line of sight) holds the largest total weight
    of ``targets``; ``None`` when no sample can be seen in any direction."""
    w = normalized_weights(log_w)
    d = targets - position
    top = np.argsort(-w, kind="stable")[:n_directions]
    cand = np.concatenate(
        [np.arctan2(d[top, 1], d[top, 0]), np.linspace(-math.pi, math.pi, 32, endpoint=False)]
    )
    for rng_ in (view_range, math.inf):
        vis = visible(city, position, cand[:, None], targets[None, :], fov_deg, rng_)
        score = vis.astype(np.float64) @ w
        if score.max() > 0:
            return float(cand[int(np.argmax(score))])
    return None


def _angle_to_action(angle: float) -> float:
    return float(((angle + math.pi) % (2 * math.pi) - math.pi) / math.pi)


@dataclass
class _Memory:
    """What the agent has seen this episode (rebuilt from observations)."""

    t: int = -1
    own: list[np.ndarray] = field(default_factory=list)
    chaser_seen: list[np.ndarray | None] = field(default_factory=list)
    plan: np.ndarray | None = None  # positions x_{plan_t} .. the agent follows
    plan_t: int = 0
    last_action: np.ndarray | None = None
    gaze: float = 0.0


class PlannerAgent:
    """One agent of any role and level; see the module docstring.  Build with :func:`make_agent`."""

    def __init__(self, role: Role, level: int, city: City, config: AgentConfig) -> None:
        self.role: Role = role
        self.level = level
        self.city = city
        self.config = config
        sampler = PathSampler(city, config.rrt_config(), config.rrt_backend)
        bank = get_path_bank(city, config, sampler)
        self.model = PlanningModel(city, sampler, config.model_config(), bank)
        self._runner_start = city.landmark(config.runner_start) if config.runner_start else None
        self._pool: ProcessPoolExecutor | None = None
        self.rng = np.random.default_rng()
        self.diagnostics: dict[str, Any] = {}
        self._mem = _Memory()

    # -- the agent interface ---------------------------------------------------------------
    def reset(self, seed: int | np.random.SeedSequence | None = None) -> None:
        """Start a new episode; ``seed`` fixes every draw the agent makes."""
        self.rng = np.random.default_rng(seed)
        self._mem = _Memory()
        self.diagnostics = {}

    def act(self, observation: np.ndarray, info: dict[str, Any] | None = None) -> np.ndarray:
        """The action for this observation (``Box(-1, 1, (3,))``: velocity / speed, gaze / pi)."""
        obs = np.asarray(observation, dtype=np.float64)
        if obs.shape != (core.OBS_DIM,):
            raise ValueError(f"observation must have shape ({core.OBS_DIM},), got {obs.shape}")
        t = int(round(obs[core.OBS_T]))
        mem = self._mem
        if t == mem.t and mem.last_action is not None:
            return mem.last_action.copy()
        if t < mem.t or (t > 0 and mem.t < 0) or t > mem.t + 1:
            if t != 0:
                raise ValueError(
                    f"observation at step {t} but the agent last acted at step {mem.t}; "
                    "call reset() at the start of each episode and act on every step"
                )
            self._mem = mem = _Memory()
        self._observe(obs, info, t)
        if t >= self.config.max_cycles:
            action = np.array([0.0, 0.0, _angle_to_action(mem.gaze)], dtype=np.float32)
        else:
            target = self._decide(obs, t)
            action = self._action_towards(target)
        mem.last_action = action
        return action.copy()

    def close(self) -> None:
        """Shut the worker pool down (also done at garbage collection)."""
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None

    def __del__(self) -> None:
        with contextlib.suppress(Exception):  # interpreter shutdown
            self.close()

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_pool"] = None
        return state

    # -- memory ------------------------------------------------------------------------------
    def _observe(self, obs: np.ndarray, info: dict[str, Any] | None, t: int) -> None:
        mem = self._mem
        mem.t = t
        if info is not None and "position" in info:  # exact float64: always free
            pos = np.asarray(info["position"], dtype=np.float64).copy()
        else:
            pos = self._free(obs[core.OBS_X : core.OBS_Y + 1].copy())
        mem.own.append(pos)
        if self.role == "runner":
            seen = obs[core.OBS_OTHER_SEEN] > 0.5
            other = obs[core.OBS_OTHER_X : core.OBS_OTHER_Y + 1]
            mem.chaser_seen.append(self._free(other.copy()) if seen else None)
        if t == 0:
            g = obs[core.OBS_GAZE_COS : core.OBS_GAZE_SIN + 1]
            mem.gaze = float(math.atan2(g[1], g[0]))

    def _free(self, p: np.ndarray) -> np.ndarray:
        """Observations are float32: nudge a point that rounding put inside a wall back out."""
        if not self.city.in_building(p):
            return p
        from shapely import Point

        fp = self.city.footprint
        b = fp.boundary.interpolate(fp.boundary.project(Point(p)))
        out = np.array([b.x, b.y])
        step = out - p
        return out + 1e-9 * step / max(np.hypot(*step), 1e-15)

    def _chaser_past(self) -> np.ndarray:
        """Chaser positions x^C_0..x^C_t as known to this agent."""
        if self.role == "chaser":
            return np.array(self._mem.own)
        seen = self._mem.chaser_seen
        first = next((p for p in seen if p is not None), None)
        if first is None:  # never seen: imagine it at a random landmark
            first = self.city.landmark_xy[self.rng.integers(len(self.city.landmark_names))]
        past, last = [], first
        for p in seen:
            last = p if p is not None else last
            past.append(last)
        return np.array(past)

    # -- decisions ---------------------------------------------------------------------------
    def _decide(self, obs: np.ndarray, t: int) -> np.ndarray:
        if self.level == 0:
            return self._follow_naive(obs, t)
        if self.role == "runner":
            return self._runner_decision(obs, t)
        return self._chaser_decision(t)

    def _plan_position(self, t: int) -> np.ndarray | None:
        mem = self._mem
        if mem.plan is None:
            return None
        i = t - mem.plan_t
        if not (0 <= i < len(mem.plan) - 1):
            return None
        if np.hypot(*(mem.plan[i] - mem.own[-1])) > 1e-6:  # knocked off the plan
            return None
        return mem.plan[i + 1]

    def _goal(self, obs: np.ndarray) -> np.ndarray:
        return obs[core.OBS_GOAL_X : core.OBS_GOAL_Y + 1].astype(np.float64)

    def _follow_naive(self, obs: np.ndarray, t: int) -> np.ndarray:
        nxt = self._plan_position(t)
        if nxt is not None:
            return nxt
        pos = self._mem.own[-1]
        if self.role == "runner":
            goal = self._snap_landmark(self._goal(obs))
            if np.hypot(*(goal - pos)) <= 1e-9:
                return pos
        else:
            goal = self.city.landmark_xy[self.rng.integers(len(self.city.landmark_names))]
        path = self.model.sampler.sample_many(
            pos[None], goal[None], self._remaining(t) + 1, self.rng
        )[0]
        self._set_plan(path, t)
        return path[1]

    def _snap_landmark(self, p: np.ndarray) -> np.ndarray:
        """The observation holds the goal in float32: use the exact landmark it names."""
        d = np.hypot(*(self.city.landmark_xy - p).T)
        i = int(np.argmin(d))
        return self.city.landmark_xy[i].copy() if d[i] < 1e-5 else p

    def _remaining(self, t: int) -> int:
        return max(self.config.max_cycles - t, 1)

    def _set_plan(self, path: np.ndarray, t: int) -> None:
        self._mem.plan = path
        self._mem.plan_t = t

    def _runner_decision(self, obs: np.ndarray, t: int) -> np.ndarray:
        cfg = self.config
        mem = self._mem
        due = cfg.replan_every is not None and (t - mem.plan_t) >= cfg.replan_every
        nxt = self._plan_position(t)
        if nxt is not None and not due:
            return nxt
        pos = mem.own[-1]
        goal = self._snap_landmark(self._goal(obs))
        n = cfg.n_candidates
        futures = self.model.sampler.sample_many(
            np.broadcast_to(pos, (n, 2)),
            np.broadcast_to(goal, (n, 2)),
            self._remaining(t) + 1,
            self.rng,
        )
        past = np.broadcast_to(np.array(mem.own[:-1]).reshape(t, 2), (n, t, 2))
        candidates = np.concatenate([past, futures], axis=1)
        sit = Situation(t, self._chaser_past())
        imagined = self.model.chaser(sit, self.level - 1, n, cfg.inner_L, self.rng)
        log_w = self.model.runner_log_weights(candidates, imagined.paths) + imagined.log_weights
        pick = int(multinomial_resample(self.rng, log_w, 1)[0])
        self._set_plan(futures[pick], t)
        self.diagnostics = {
            "role": self.role,
            "level": self.level,
            "t": t,
            "log_z": {"runner": float(log_mean_exp(log_w))},
            "ess": ess(log_w),
            "fractional_ess": ess(log_w) / n,
            "particles": candidates,
            "log_weights": log_w,
            "chosen": pick,
            "imagined_chasers": imagined.paths,
        }
        return futures[pick][1]

    def _chaser_samples(self, sit: Situation) -> ChaserSamples:
        cfg = self.config
        sizes = _chunk_sizes(cfg.K, cfg.n_chunks)
        seeds = np.random.SeedSequence(self.rng.integers(0, 2**63)).spawn(len(sizes))
        if cfg.workers == 1:
            parts = [
                self.model.chaser(sit, self.level, n, cfg.L, np.random.default_rng(s))
                for n, s in zip(sizes, seeds, strict=True)
            ]
        else:
            pool = self._get_pool()
            futs = [
                pool.submit(_chaser_chunk, sit, self.level, n, cfg.L, s)
                for n, s in zip(sizes, seeds, strict=True)
            ]
            parts = [f.result() for f in futs]
        return _concat_chaser_samples(parts)

    def _get_pool(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                max_workers=self.config.workers,
                mp_context=mp.get_context("spawn"),
                initializer=_init_worker,
                initargs=(
                    self.city,
                    self.config.rrt_config(),
                    self.config.model_config(),
                    self.model.bank,
                    self.config.rrt_backend,
                ),
            )
        return self._pool

    def _chaser_decision(self, t: int) -> np.ndarray:
        cfg = self.config
        sit = Situation(t, self._chaser_past(), self._runner_start)
        samples = self._chaser_samples(sit)
        log_w = samples.log_weights
        ancestors = multinomial_resample(self.rng, log_w, cfg.K)
        chosen = int(ancestors[0])
        target = samples.paths[chosen, t + 1]
        runners = samples.runners
        assert runners is not None
        r_logw = runners.log_weights.reshape(-1)
        belief = runners.paths[:, :, t + 1].reshape(-1, 2)
        gaze = None
        if cfg.gaze == "belief" and np.isfinite(r_logw).any():
            gaze = belief_gaze(self.city, target, belief, r_logw, cfg.fov_deg, cfg.view_range)
        if gaze is None:
            step = target - self._mem.own[-1]
            gaze = (
                float(math.atan2(step[1], step[0])) if np.hypot(*step) > 1e-12 else self._mem.gaze
            )
        self._mem.gaze = gaze
        finite = r_logw[np.isfinite(r_logw)]
        self.diagnostics = {
            "role": self.role,
            "level": self.level,
            "t": t,
            "log_z": {
                "chaser": float(log_mean_exp(log_w)),
                "runner": float(log_mean_exp(r_logw)) if finite.size else -math.inf,
            },
            "ess": ess(log_w),
            "fractional_ess": ess(log_w) / cfg.K,
            "particles": samples.paths[ancestors],
            "particle_log_weights": log_w,
            "ancestors": ancestors,
            "chosen": chosen,
            "runner_samples": runners.paths,
            "runner_log_weights": runners.log_weights,
            "visible_steps": samples.visible_steps,
            "imagined_chasers": runners.imagined_chasers,
            "belief_positions": belief,
            "belief_log_weights": r_logw,
            "gaze": gaze,
        }
        return target

    # -- action ------------------------------------------------------------------------------
    def _action_towards(self, target: np.ndarray) -> np.ndarray:
        pos = self._mem.own[-1]
        step = (np.asarray(target, dtype=np.float64) - pos) / self.config.speed
        norm = float(np.hypot(*step))
        if norm > 1.0:  # planner steps have length speed; guard float round-off
            step /= norm
        if not (self.role == "chaser" and self.level >= 1) and norm > 1e-12:
            self._mem.gaze = float(math.atan2(step[1], step[0]))
        return np.array([step[0], step[1], _angle_to_action(self._mem.gaze)], dtype=np.float32)

    # -- rendering ---------------------------------------------------------------------------
    def overlays(self, max_paths: int = 32) -> dict[str, Any]:
        """Env render overlays of the last decision (imagined runner positions and paths,
        the chosen plan), as ``{key: pursuit_env.render.Overlay}``."""
        from pursuit_env.render import Overlay

        d = self.diagnostics
        out: dict[str, Any] = {}
        if not d:
            return out
        t = d["t"]
        if self.role == "chaser" and "belief_positions" in d:
            w = normalized_weights(d["belief_log_weights"])
            heavy = np.argsort(-w, kind="stable")[:256]
            out["belief"] = Overlay(
                points=d["belief_positions"][heavy], color=(200, 0, 200), label="believed runner"
            )
            rs = d["runner_samples"].reshape(-1, *d["runner_samples"].shape[2:])
            out["imagined_runners"] = Overlay(
                paths=tuple(rs[i, t:] for i in heavy[:max_paths]), color=(230, 120, 230), alpha=0.35
            )
            out["plans"] = Overlay(
                paths=tuple(p[t:] for p in d["particles"][:max_paths]),
                color=(60, 60, 230),
                alpha=0.3,
            )
        elif "particles" in d:
            out["imagined_chasers"] = Overlay(
                paths=tuple(p[t:] for p in d["imagined_chasers"][:max_paths]),
                color=(60, 60, 230),
                alpha=0.3,
            )
        return out


def make_agent(
    role: Role, level: int | str, city: str | City = "bremen", **options: Any
) -> PlannerAgent:
    """Build a planner agent: ``make_agent("chaser", "smart", K=128, L=16)``.

    ``role`` is ``"chaser"`` or ``"runner"``; ``level`` an int ``>= 0`` or a name (chaser:
    naive/smart/smartest, runner: naive/smarter); ``city`` the map every agent knows; the
    options are the fields of :class:`AgentConfig`.
    """
    lvl = parse_level(role, level)
    known = {f.name for f in fields(AgentConfig)}
    unknown = sorted(set(options) - known)
    if unknown:
        raise TypeError(f"unknown agent option(s) {unknown}; known options: {sorted(known)}")
    if "workers" in options and options["workers"] in (0, -1):
        options["workers"] = os.cpu_count() or 1
    config = AgentConfig(**options)
    return PlannerAgent(role, lvl, load_city(city), config)


def agent_options(config: AgentConfig) -> dict[str, Any]:
    """The config as keyword options (for logging and for rebuilding an agent)."""
    return asdict(config)
