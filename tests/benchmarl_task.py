"""A BenchMARL task for ``pursuit_v0`` (imported only by ``test_marl_libs.py`` once benchmarl
is known to be installed).  BenchMARL pickles the task into its experiment folder, so the
class lives at module level."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from benchmarl.environments.pettingzoo.common import PettingZooClass
from torchrl.envs import EnvBase
from torchrl.envs.libs.pettingzoo import PettingZooWrapper

from pursuit_env import pursuit_v0


class PursuitTask(PettingZooClass):  # type: ignore[misc]
    """BenchMARL's PettingZoo task class with the pursuit env as its factory; ``config`` holds
    the env's constructor keywords (``max_cycles`` is required: BenchMARL reads it)."""

    def get_env_fun(
        self, num_envs: int, continuous_actions: bool, seed: int | None, device: Any
    ) -> Callable[[], EnvBase]:
        kwargs = dict(self.config)
        return lambda: PettingZooWrapper(
            pursuit_v0.parallel_env(**kwargs),
            return_state=True,
            use_mask=False,
            seed=seed,
            device=device,
        )

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return False

    def has_state(self) -> bool:
        return True

    def has_render(self, env: EnvBase) -> bool:
        return False

    @staticmethod
    def env_name() -> str:
        return "pursuit"
