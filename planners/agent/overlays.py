"""Render overlays of a planner agent's last decision, drawn from its typed
:class:`~planners.agent.decision.Decision` and nothing else: a chaser's believed runner
positions, the runner paths it imagines and its resampled plans; a runner's imagined chasers."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from planners.agent.decision import Decision
from planners.inference import normalized_weights
from planners.models import ChaserSamples, RunnerSamples

if TYPE_CHECKING:
    from pursuit_env.render import Overlay

__all__ = ["decision_overlays"]


def decision_overlays(decision: Decision | None, max_paths: int = 32) -> dict[str, Overlay]:
    """``{key: pursuit_env.render.Overlay}`` of ``decision`` (empty for ``None``): at most
    ``max_paths`` paths per overlay, each from the decision's step ``t`` on; a chaser's belief
    shows its heaviest runner samples."""
    from pursuit_env.render import Overlay

    out: dict[str, Overlay] = {}
    if decision is None:
        return out
    t = decision.t
    if decision.role == "chaser":
        c: ChaserSamples = decision.step.proposed
        runners = c.runners
        assert runners is not None
        belief = runners.paths[:, :, t + 1].reshape(-1, 2)
        w = normalized_weights(runners.log_weights.reshape(-1))
        heavy = np.argsort(-w, kind="stable")[:256]
        out["belief"] = Overlay(
            points=belief[heavy],
            color=(200, 0, 200),
            label="chaser's believed runner positions",
        )
        rs = runners.paths.reshape(-1, *runners.paths.shape[2:])
        out["imagined_runners"] = Overlay(
            paths=tuple(rs[i, t:] for i in heavy[:max_paths]),
            color=(230, 120, 230),
            alpha=0.35,
            label="runner paths the chaser imagines",
        )
        out["plans"] = Overlay(
            paths=tuple(p[t:] for p in decision.step.particles.paths[:max_paths]),
            color=(20, 150, 70),
            alpha=0.35,
            label="chaser's plans (resampled)",
        )
    else:
        r: RunnerSamples = decision.step.proposed
        assert r.imagined_chasers is not None
        imagined = r.imagined_chasers.reshape(-1, *r.imagined_chasers.shape[2:])
        out["imagined_chasers"] = Overlay(
            paths=tuple(p[t:] for p in imagined[:max_paths]),
            color=(0, 160, 190),
            alpha=0.35,
            label="chasers the runner imagines",
        )
    return out
