"""beamtrack's library: trajectory tracking among landmarks and binary sensor beams.

The core sub-packages (``geometry``, ``estimation``, ``control``, ``robots``, ``sim``) are pure:
numpy arrays in, numpy arrays or frozen dataclasses out, no files, no printing, no global state.
``io``, ``artifacts`` and ``stages`` form the I/O shell used by the command line.

Importing the package points numba's on-disk cache at a directory named by the content of the
modules with compiled code (:data:`COMPILED_MODULES`), see :func:`numba_cache_dir`.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import sys
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

__version__ = "0.1.0"

#: The modules holding numba-compiled functions (or formulas registered with numba, see
#: :mod:`pipeline.estimation.kernel_formulas`), relative to this package. numba keys a cached
#: function by its own source file only, and these functions call and inline each other across
#: files, so the cache directory is named by the hash of all of them together.
COMPILED_MODULES = (
    "switching/kernels.py",
    "switching/adjoint.py",
    "switching/forward_pass.py",
    "switching/loops.py",
    "estimation/kernel_formulas.py",
    "estimation/kernels.py",
    "sim/epuck_formulas.py",
    "sim/epuck_compiled_step.py",
)


def numba_cache_dir() -> Path:
    """Where numba caches the compiled functions: ``pipeline/__pycache__/numba-DIGEST``, DIGEST
    the SHA-256 (first 16 hex digits) of :data:`COMPILED_MODULES` and numba's version.

    An edit of any of those modules (or another numba) starts a fresh cache, so a function that
    inlines a kernel from another file is never loaded stale.
    """
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for name in COMPILED_MODULES:
        digest.update(name.encode())
        digest.update((root / name).read_bytes())
    with contextlib.suppress(PackageNotFoundError):  # without metadata, the sources alone
        digest.update(version("numba").encode())
    return root / "__pycache__" / f"numba-{digest.hexdigest()[:16]}"


def _use_numba_cache_dir() -> None:
    """Point numba's cache at :func:`numba_cache_dir` unless the user set ``NUMBA_CACHE_DIR``
    or the package directory is not writable (numba's default locations apply then)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    path = numba_cache_dir()
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return
    if not os.access(path, os.W_OK):
        return
    os.environ["NUMBA_CACHE_DIR"] = str(path)
    numba = sys.modules.get("numba")
    if numba is not None:  # imported before this package: its configuration is already read
        numba.config.CACHE_DIR = str(path)


_use_numba_cache_dir()
