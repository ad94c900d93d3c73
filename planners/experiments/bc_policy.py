"""The behaviour-cloned policy of :mod:`planners.experiments.bc`, on its own: an MLP held as
numpy arrays (acting needs no torch).  It is a module of its own so that the episode loop of
:mod:`planners.experiments.datasets` (spec ``bc:PATH``) can load a policy without importing
the training code, which imports that loop (no import cycle).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["BCPolicy"]


class BCPolicy:
    """An MLP policy held as numpy arrays: ``tanh`` hidden layers, ``tanh`` output.

    ``act(observation, info)`` scales the observation to ``[-1, 1]`` with the observation box
    ``(low, high)`` and returns the float32 action; ``reset(seed)`` does nothing (the policy is
    deterministic).
    """

    def __init__(
        self,
        weights: Sequence[np.ndarray],
        biases: Sequence[np.ndarray],
        low: np.ndarray,
        high: np.ndarray,
    ) -> None:
        if len(weights) != len(biases) or not weights:
            raise ValueError("give one bias per weight matrix, at least one layer")
        self.weights = [np.asarray(w, dtype=np.float32) for w in weights]
        self.biases = [np.asarray(b, dtype=np.float32) for b in biases]
        self.low = np.asarray(low, dtype=np.float32)
        self.high = np.asarray(high, dtype=np.float32)

    def scale(self, observations: np.ndarray) -> np.ndarray:
        """Observations (``(..., 14)``) scaled to ``[-1, 1]`` by the observation box."""
        span = np.where(self.high > self.low, self.high - self.low, 1.0)
        return (2.0 * (np.asarray(observations, dtype=np.float32) - self.low) / span - 1.0).astype(
            np.float32
        )

    def forward(self, observations: np.ndarray) -> np.ndarray:
        """Actions of a batch of observations (``(n, 14) -> (n, 3)``)."""
        h = self.scale(observations)
        for w, b in zip(self.weights, self.biases, strict=True):
            h = np.tanh(h @ w.T + b)
        return h.astype(np.float32)

    def reset(self, seed: Any = None) -> None:
        pass

    def act(self, observation: np.ndarray, info: dict[str, Any] | None = None) -> np.ndarray:
        a = self.forward(np.asarray(observation, dtype=np.float32)[None])[0]
        return np.clip(a, -1.0, 1.0).astype(np.float32)

    def save(self, path: str | Path) -> None:
        """Write the policy to ``path`` (``.npz``, atomically)."""
        from planners.experiments.storage import save_npz_atomic

        arrays: dict[str, np.ndarray] = {"low": self.low, "high": self.high}
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            arrays[f"w{i}"], arrays[f"b{i}"] = w, b
        save_npz_atomic(path, **arrays)

    def digest(self) -> str:
        """SHA-256 of the weights and the observation box (names one trained policy)."""
        import hashlib

        h = hashlib.sha256()
        for a in (self.low, self.high, *self.weights, *self.biases):
            h.update(f"{a.dtype.str}{a.shape}".encode())
            h.update(np.ascontiguousarray(a).tobytes())
        return h.hexdigest()

    @classmethod
    def load(cls, path: str | Path) -> BCPolicy:
        with np.load(path, allow_pickle=False) as z:
            n = sum(1 for k in z.files if k.startswith("w"))
            return cls(
                [z[f"w{i}"] for i in range(n)], [z[f"b{i}"] for i in range(n)], z["low"], z["high"]
            )
