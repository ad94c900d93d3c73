"""pursuit_env: a PettingZoo pursuit-evasion environment on polygonal city maps.

``from pursuit_env import pursuit_v0; pursuit_v0.parallel_env()`` is the two-agent env;
importing the package also registers the Gym ids ``pursuit_env/Chaser-v0`` and
``pursuit_env/Runner-v0`` (see :mod:`pursuit_env.wrappers`), whose opponents are looked up by
name in :mod:`pursuit_env.opponents` (filled by installed packages through entry points).
"""

from pathlib import Path as _Path

from pursuit_env import kernel_cache as _kernel_cache

_kernel_cache.use_kernel_cache(_Path(__file__).parent)  # before any kernel is decorated
if _kernel_cache.os.environ.get(_kernel_cache.COMPILE_LOG_ENV):
    _kernel_cache.record_compile_times(_kernel_cache.os.environ[_kernel_cache.COMPILE_LOG_ENV])

from pursuit_env import opponents, pursuit_v0
from pursuit_env.agent import Agent
from pursuit_env.city import City, CityError, bundled_cities, load_city
from pursuit_env.config import AGENTS, CHASER, RUNNER, EnvConfig
from pursuit_env.errors import (
    ActionTypeError,
    ConfigError,
    InvalidActionError,
    InvalidOptionError,
    InvalidSeedError,
    PursuitEnvError,
    SeedTypeError,
    StepOrderError,
    UnknownAgentError,
)
from pursuit_env.pursuit_v0 import PursuitParallelEnv
from pursuit_env.render import HeadlessRenderWarning, Overlay, RenderError, draw_frame
from pursuit_env.scripted import GreedyAgent, RandomAgent
from pursuit_env.state import WorldState
from pursuit_env.wrappers import ENV_IDS, SingleAgentEnv, register_envs

__all__ = [
    "City",
    "CityError",
    "bundled_cities",
    "load_city",
    "pursuit_v0",
    "opponents",
    "PursuitParallelEnv",
    "EnvConfig",
    "WorldState",
    "AGENTS",
    "CHASER",
    "RUNNER",
    "Agent",
    "PursuitEnvError",
    "ConfigError",
    "InvalidActionError",
    "ActionTypeError",
    "InvalidOptionError",
    "InvalidSeedError",
    "SeedTypeError",
    "UnknownAgentError",
    "StepOrderError",
    "Overlay",
    "RenderError",
    "HeadlessRenderWarning",
    "draw_frame",
    "GreedyAgent",
    "RandomAgent",
    "SingleAgentEnv",
    "ENV_IDS",
    "register_envs",
]

register_envs()
