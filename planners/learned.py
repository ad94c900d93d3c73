"""A saved Stable-Baselines3 model as a pursuit agent (``reset(seed)``, ``act(obs, info)``).

Needs the ``rl`` extra (stable-baselines3, torch) only when a model is loaded; the module
imports without it::

    from planners.learned import SB3Policy
    chaser = SB3Policy("runs/ppo-chaser/model.zip")        # deterministic (the mean action)
    chaser.reset(seed=0)
    action = chaser.act(observation, info)                 # float32 (3,), inside [-1, 1]

Actions are clipped to the env's action box, as SB3's ``predict`` does (the env itself rejects
actions outside it).  With ``deterministic=False`` the action is sampled with torch's
generator forked and seeded from the agent's own Generator (seeded by ``reset(seed)``): a
seeded episode is reproducible and torch's global random state is left unchanged.  PPO
optimizes the sampled policy, so rank learned agents with ``deterministic=False`` too (the
README's PPO result compares both).

Models written by ``scripts/train_ppo.py`` scale observations inside the policy with
:func:`box_scaler_class`, saved with the model by name (``planners.learned.BoxScaler``).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from planners.errors import AgentConfigError, MissingExtraError
from pursuit_env.state import OBS_DIM, action_space

__all__ = ["SB3Policy", "load_sb3_model", "box_scaler_class", "RL_EXTRA_HINT"]

RL_EXTRA_HINT = (
    'install the optional "rl" extra: pip install torch==2.13.0 && pip install -e ".[rl]" '
    "(stable-baselines3, supersuit)"
)


def load_sb3_model(path: str | os.PathLike[str], algo: str = "PPO", device: str = "cpu") -> Any:
    """Load an SB3 model of class ``stable_baselines3.<algo>`` from ``path`` (a ``.zip``).

    Raises :class:`~planners.errors.MissingExtraError` (an ``ImportError``) naming the ``rl`` extra when Stable-Baselines3 is missing and
    FileNotFoundError when the file does not exist.
    """
    try:
        import stable_baselines3
    except ImportError as exc:
        raise MissingExtraError(
            f"loading an SB3 model needs stable-baselines3: {RL_EXTRA_HINT}"
        ) from exc
    p = Path(path)
    if not p.exists() and p.suffix != ".zip" and p.with_suffix(".zip").exists():
        p = p.with_suffix(".zip")
    if not p.exists():
        raise FileNotFoundError(f"no SB3 model at {str(path)!r}")
    cls = getattr(stable_baselines3, algo, None)
    if cls is None:
        raise AgentConfigError(f"stable_baselines3 has no algorithm {algo!r}")
    return cls.load(str(p), device=device)


def box_scaler_class() -> Any:
    """:class:`BoxScaler`, defined on first call (it subclasses an SB3 class, so SB3 and torch
    are imported only then)."""
    global _BOX_SCALER
    if _BOX_SCALER is not None:
        return _BOX_SCALER
    try:
        import torch
        from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
    except ImportError as exc:
        raise MissingExtraError(
            f"BoxScaler needs stable-baselines3 and torch: {RL_EXTRA_HINT}"
        ) from exc

    class _BoxScaler(BaseFeaturesExtractor):  # type: ignore[misc]
        """Features extractor mapping a bounded Box observation affinely onto ``[-1, 1]``.

        ``pursuit_v0``'s observation mixes positions in the city bounds with the step count
        ``t`` in ``[0, max_cycles]``; unscaled, ``t`` dominates a fresh MLP's inputs.  The
        bounds come from the observation space, so the scaling is saved with the model (no
        ``VecNormalize`` statistics to carry around).  Dimensions with equal or infinite bounds
        pass through unchanged.
        """

        def __init__(self, observation_space: Any) -> None:
            low = np.asarray(observation_space.low, dtype=np.float64).reshape(-1)
            high = np.asarray(observation_space.high, dtype=np.float64).reshape(-1)
            super().__init__(observation_space, features_dim=int(low.size))
            ok = np.isfinite(low) & np.isfinite(high) & (high > low)
            centre = np.where(ok, 0.5 * (low + high), 0.0)
            half = np.where(ok, 0.5 * (high - low), 1.0)
            self.register_buffer("obs_centre", torch.as_tensor(centre, dtype=torch.float32))
            self.register_buffer("obs_half_width", torch.as_tensor(half, dtype=torch.float32))

        def forward(self, observations: Any) -> Any:
            flat = observations.reshape(observations.shape[0], -1).float()
            return (flat - self.obs_centre) / self.obs_half_width

    _BoxScaler.__name__ = _BoxScaler.__qualname__ = "BoxScaler"
    _BoxScaler.__module__ = __name__
    _BOX_SCALER = _BoxScaler
    return _BOX_SCALER


_BOX_SCALER: Any = None


def __getattr__(name: str) -> Any:
    # ``planners.learned.BoxScaler`` without importing SB3 at import time: a saved
    # model names the class by this path, and loading it looks the name up here
    if name == "BoxScaler":
        return box_scaler_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class SB3Policy:
    """A saved SB3 model playing one role of ``pursuit_v0``.

    Parameters
    ----------
    path:
        The model file written by ``model.save(...)`` (``scripts/train_ppo.py`` writes
        ``OUT/model.zip``).
    deterministic:
        True: the policy's mode (the mean for PPO's Gaussian); False: a sample (see the module
        docstring for seeding).
    device:
        Torch device for the network (``"cpu"`` by default: these MLPs are tiny).
    algo:
        The SB3 algorithm class the file was saved from (``"PPO"``, ``"SAC"``, ...).

    The model is loaded on first use (:meth:`load`, :meth:`act`), checked against the env's
    spaces (observation ``(14,)``, action ``(3,)``).  Pickling keeps the path and options, not
    the network: a copy in another process loads the file again (so the file must be
    readable there).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        deterministic: bool = True,
        device: str = "cpu",
        algo: str = "PPO",
    ) -> None:
        self.path = Path(path)
        self.deterministic = bool(deterministic)
        self.device = device
        self.algo = algo
        self._model: Any = None
        self._rng = np.random.default_rng()
        self._action_space = action_space()

    # -- loading -----------------------------------------------------------------------------
    @property
    def model(self) -> Any:
        """The SB3 model (loaded on first access)."""
        if self._model is None:
            self.load()
        return self._model

    def load(self) -> SB3Policy:
        """Load the model now (raises :class:`~planners.errors.MissingExtraError`, an
        ``ImportError``; ``FileNotFoundError``; :class:`~planners.errors.AgentConfigError`, a
        ``ValueError``, for an unknown algorithm or a model of other spaces)."""
        model = load_sb3_model(self.path, self.algo, self.device)
        obs_shape = tuple(getattr(model.observation_space, "shape", ()) or ())
        act_shape = tuple(getattr(model.action_space, "shape", ()) or ())
        if obs_shape != (OBS_DIM,) or act_shape != self._action_space.shape:
            raise AgentConfigError(
                f"{self.path} was trained on observations {obs_shape} and actions {act_shape}; "
                f"pursuit_v0 has observations ({OBS_DIM},) and actions "
                f"{self._action_space.shape}"
            )
        self._model = model
        return self

    # -- the agent interface -----------------------------------------------------------------
    def reset(self, seed: int | np.random.SeedSequence | None = None) -> None:
        """Start an episode; ``seed`` fixes the samples of a stochastic policy."""
        self._rng = np.random.default_rng(seed)

    def act(self, observation: np.ndarray, info: dict[str, Any] | None = None) -> np.ndarray:
        """The action for ``observation``: float32 ``(3,)``, clipped to ``[-1, 1]``."""
        obs = np.asarray(observation, dtype=np.float32)
        if obs.shape != (OBS_DIM,):
            raise ValueError(f"observation must have shape ({OBS_DIM},), got {obs.shape}")
        model = self.model
        if self.deterministic:
            action, _ = model.predict(obs, deterministic=True)
        else:
            import torch

            with torch.random.fork_rng(devices=[]):
                torch.manual_seed(int(self._rng.integers(0, 2**63 - 1)))
                action, _ = model.predict(obs, deterministic=False)
        space = self._action_space
        out = np.asarray(action, dtype=np.float32).reshape(space.shape)
        return np.clip(out, space.low, space.high).astype(np.float32)

    def overlays(self) -> dict[str, Any]:
        """A learned policy has no beliefs to draw (same interface as the planners)."""
        return {}

    def close(self) -> None:
        """Drop the network (it is loaded again if the policy acts again)."""
        self._model = None

    # -- pickling ----------------------------------------------------------------------------
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_model"] = None  # reloaded from `path` on first use
        return state

    def __repr__(self) -> str:
        return (
            f"SB3Policy({str(self.path)!r}, deterministic={self.deterministic}, "
            f"device={self.device!r}, algo={self.algo!r})"
        )
