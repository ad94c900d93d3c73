"""The agent's path sampler and its landmark path banks: :func:`make_path_sampler` is the one
place where the agents build a sampler, :func:`get_path_bank` the bank a config asks for
(built once per process), :func:`ensure_path_bank_file` a bank saved for worker processes."""

from __future__ import annotations

import hashlib
import os
from typing import Any, Literal

import numpy as np

from planners.agent.config import AgentConfig
from planners.models import LandmarkPathBank
from planners.rrt import PathSampler
from pursuit_env.city import City, load_city
from pursuit_env.config import DEFAULT_SPEED, EnvConfig

__all__ = ["ensure_path_bank_file", "get_path_bank", "make_path_sampler"]


def make_path_sampler(city: City, config: AgentConfig) -> PathSampler:
    """The one place where the agents build a path sampler (in the agent, in each worker
    process and for path banks)."""
    return PathSampler(city, config.rrt_config(), backend=config.rrt_backend)


# -- landmark path banks, built once per process ------------------------------------------------
_BANKS: dict[tuple[Any, ...], LandmarkPathBank] = {}


def _geometry_key(city: City) -> str:
    """A digest of what a landmark path bank depends on in ``city``: its bounds, building edges
    (and where each building's edges start) and landmark positions, not its name."""
    h = hashlib.sha256(repr(tuple(float(b) for b in city.bounds)).encode())
    for arr in (city.edges, city.building_edge_start, city.landmark_xy):
        a = np.ascontiguousarray(arr)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def get_path_bank(city: City, config: AgentConfig, sampler: PathSampler) -> LandmarkPathBank | None:
    """The runner path bank the config asks for (cached per process), or ``None``.

    A built bank is cached under the city's geometry (:func:`_geometry_key`), the sampler's
    config and backend, ``T``, the bank's size and seed, so cities that share a name but not
    their buildings or landmarks get banks of their own; a bank file is cached under its path.
    """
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
            _geometry_key(city),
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
    speed: float = DEFAULT_SPEED,
    backend: Literal["compiled", "ompl"] = "compiled",
) -> str:
    """Build the landmark path bank once and save it (``.npz``) unless the file exists; the
    experiment scripts pass the file to every agent (``runner_path_bank=path``) so that worker
    processes load it instead of re-planning it."""
    path = os.fspath(path)
    if not os.path.exists(path):
        env = EnvConfig(city=load_city(city), max_cycles=horizon, speed=speed)
        c = env.resolved_city
        bank = LandmarkPathBank.build(
            c, make_path_sampler(c, AgentConfig(env=env, rrt_backend=backend)), horizon, size, seed
        )
        tmp = path + ".tmp.npz"
        bank.save(tmp)
        os.replace(tmp, path)
    return path
