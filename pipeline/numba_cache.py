"""Where numba caches the compiled functions on disk, configured by the modules that compile.

numba keys a cached function by its own source file only, but the compiled functions of
:data:`pipeline.COMPILED_MODULES` call and inline each other across files, so their cache lives in
one directory named by the content of all of them (:func:`numba_cache_dir`). Every module that
defines cached compiled functions calls :func:`use_numba_cache` before its first
``numba.njit(cache=True)``: the cache is configured where compiled code is first needed, and
importing :mod:`pipeline` (or the command line) changes nothing.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import sys
from pathlib import Path

from . import COMPILED_MODULES

#: The package directory, which :data:`COMPILED_MODULES` are relative to.
ROOT = Path(__file__).resolve().parent


def numba_cache_dir() -> Path:
    """Where numba caches the compiled functions: ``pipeline/__pycache__/numba-DIGEST``, DIGEST
    the SHA-256 (first 16 hex digits) of :data:`pipeline.COMPILED_MODULES` and numba's version.

    An edit of any of those modules (or another numba) starts a fresh cache, so a function that
    inlines a kernel from another file is never loaded stale. Computing the path creates nothing.
    """
    digest = hashlib.sha256()
    for name in COMPILED_MODULES:
        digest.update(name.encode())
        digest.update((ROOT / name).read_bytes())
    from importlib.metadata import PackageNotFoundError, version  # slow to import: here only

    with contextlib.suppress(PackageNotFoundError):  # without metadata, the sources alone
        digest.update(version("numba").encode())
    return ROOT / "__pycache__" / f"numba-{digest.hexdigest()[:16]}"


@functools.cache
def use_numba_cache() -> Path | None:
    """Point numba's cache at :func:`numba_cache_dir` (created if missing) and export it as
    ``NUMBA_CACHE_DIR``, so that subprocesses share it; once per process.

    Nothing changes when the user set ``NUMBA_CACHE_DIR`` (numba reads it; a subprocess inherits
    it) or when the directory cannot be written (numba's default locations apply then).

    Returns
    -------
    Path or None
        The directory set, or None when nothing was changed.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    path = numba_cache_dir()
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    if not os.access(path, os.W_OK):
        return None
    os.environ["NUMBA_CACHE_DIR"] = str(path)
    numba = sys.modules.get("numba")
    if numba is not None:  # imported already: its configuration is read, set it too
        numba.config.CACHE_DIR = str(path)
    return path
