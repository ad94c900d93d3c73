"""Where numba keeps the compiled kernels on disk: a folder keyed by the kernels' sources.

numba's own cache (``cache=True``) is invalidated only when the *file of the cached function*
changes, not when a compiled function it calls in another module does: after an update, a
kernel could run stale machine code of its callees.  :func:`use_kernel_cache` points numba at
``<root>/kernels-<hash>``, where the hash covers every source file of the given packages, so
any change of any kernel gives a fresh folder.  ``<root>`` is ``$NUMBA_CACHE_DIR`` when set,
else ``$XDG_CACHE_HOME/pursuit`` (``~/.cache/pursuit``).  It applies to the functions decorated
after the call; ``pursuit_env`` calls it for itself on import, and packages with kernels that
call ours (a planning package) call it again with their own folder added.  Old folders can be deleted
at any time; they are only caches.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba

__all__ = ["kernel_cache_dir", "use_kernel_cache"]


def kernel_cache_dir(*package_dirs: str | os.PathLike[str]) -> Path:
    """The cache folder for kernels whose sources are the ``*.py`` files of ``package_dirs``."""
    h = hashlib.sha256(numba.__version__.encode())
    for d in package_dirs:
        for f in sorted(Path(d).glob("*.py")):
            h.update(f.name.encode())
            h.update(f.read_bytes())
    root = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
        "pursuit",
    )
    return Path(root) / f"kernels-{h.hexdigest()[:16]}"


def use_kernel_cache(*package_dirs: str | os.PathLike[str]) -> Path:
    """Cache the kernels decorated from now on in :func:`kernel_cache_dir` of ``package_dirs``."""
    path = kernel_cache_dir(*package_dirs)
    numba.config.CACHE_DIR = str(path)  # type: ignore[attr-defined]
    return path
