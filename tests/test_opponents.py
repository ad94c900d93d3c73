"""The opponent registry of the env and the planners' entry point into it."""

from __future__ import annotations

import importlib.metadata
import re
from pathlib import Path
from typing import Any

import gymnasium as gym
import pytest

import pursuit_env
from pursuit_env import GreedyAgent, load_city
from pursuit_env.config import DEFAULT_MAX_CYCLES, DEFAULT_SPEED
from pursuit_env.opponents import ENTRY_POINT_GROUP, OpponentRegistry, UnknownOpponentError

ROOT = Path(__file__).resolve().parents[1]
KW = {"city": load_city("bremen"), "speed": DEFAULT_SPEED, "max_cycles": DEFAULT_MAX_CYCLES}


class FakeEntryPoint:
    def __init__(self, name: str, target: Any) -> None:
        self.name, self._target = name, target

    def load(self) -> Any:
        if isinstance(self._target, Exception):
            raise self._target
        return self._target


def test_the_env_package_never_mentions_the_planners():
    hits = [
        f"{p.relative_to(ROOT)}:{i}"
        for p in sorted((ROOT / "pursuit_env").rglob("*.py"))
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if re.search(r"\bplanners\b", line)
    ]
    assert hits == []


def test_registry_loads_entry_points_on_first_unknown_name():
    def register(registry: OpponentRegistry) -> None:
        registry.register("greedy", lambda role, **kw: GreedyAgent(role))

    reg = OpponentRegistry()
    reg.register("own", lambda role, **kw: GreedyAgent(role))
    reg.make("own", "runner", **KW)
    assert not reg._loaded  # a registered name needs no entry point
    reg.load_entry_points([FakeEntryPoint("ok", register), FakeEntryPoint("bad", ImportError("x"))])
    assert reg.names() == ("own", "greedy")
    assert isinstance(reg.make("greedy", "chaser", **KW), GreedyAgent)
    with pytest.raises(UnknownOpponentError, match=r"registered: own, greedy.*bad \(ImportError"):
        reg.make("smart", "chaser", **KW)


def test_registry_rejects_bad_registrations():
    reg = OpponentRegistry(group="pursuit_env.no-such-group")
    f = lambda role, **kw: GreedyAgent(role)  # noqa: E731
    reg.register("a", f)
    reg.register("a", f)  # the same factory again is fine
    with pytest.raises(ValueError, match="already registered"):
        reg.register("a", lambda role, **kw: None)
    with pytest.raises(TypeError, match="callable"):
        reg.register("b", 3)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="non-empty"):
        reg.register("", f)


def test_env_opponents_reject_planner_options():
    with pytest.raises(TypeError, match="K"):
        pursuit_env.SingleAgentEnv("chaser", opponent="scripted", opponent_options={"K": 3})


def test_planner_entry_point_registers_the_levels():
    from planners.opponents import OPPONENT_NAMES, RL_BUDGET, register

    reg = OpponentRegistry(group="pursuit_env.no-such-group")
    register(reg)
    assert set(reg.names()) == set(OPPONENT_NAMES) == {"naive", "smart", "smartest", "smarter"}
    agent = reg.make("smart", "chaser", **KW)
    assert (agent.config.K, agent.config.L, agent.config.n_candidates) == (
        RL_BUDGET["K"],
        RL_BUDGET["L"],
        RL_BUDGET["n_candidates"],
    )
    assert reg.make("smart", "chaser", **KW, K=5).config.K == 5


def test_installed_entry_point_is_the_planners():
    eps = {ep.name: ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}
    if "planners" not in eps:
        pytest.skip("the installed metadata predates the entry point (reinstall: pip install -e .)")
    assert eps["planners"].value == "planners.opponents:register"
    from planners.opponents import register

    assert eps["planners"].load() is register


def test_gym_ids_offer_the_planner_levels_by_name():
    env = gym.make("pursuit_env/Runner-v0", opponent="smart")
    assert env.unwrapped.opponent.level == 1
    assert (env.unwrapped.opponent.config.K, env.unwrapped.opponent.config.L) == (16, 4)
    assert {"scripted", "random", "naive", "smart"} <= set(
        pursuit_env.opponents.available_opponents()
    )
