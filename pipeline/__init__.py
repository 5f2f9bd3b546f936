"""beamtrack's library: trajectory tracking among landmarks and binary sensor beams.

The core sub-packages (``geometry``, ``estimation``, ``control``, ``robots``, ``switching``,
``sim``, ``replay``, ``sweeps``, ``claims``, ``design``) are pure: numpy arrays in, numpy arrays
or frozen dataclasses out, no files, no printing, no global state. ``io``, ``artifacts``,
``stages`` and ``plots`` form the I/O shell used by the command line (``tests/test_layers.py``
holds the two lists).

Importing the package has no side effects. The modules with compiled code
(:data:`COMPILED_MODULES`) point numba's on-disk cache at a directory named by their content
when they are imported (:mod:`pipeline.numba_cache`).
"""

from __future__ import annotations

__version__ = "0.1.0"

#: The modules holding numba-compiled functions (or formulas registered with numba, see
#: :mod:`pipeline.estimation.kernel_formulas`), relative to this package. numba keys a cached
#: function by its own source file only, and these functions call and inline each other across
#: files, so the cache directory is named by the hash of all of them together
#: (:func:`pipeline.numba_cache.numba_cache_dir`).
COMPILED_MODULES = (
    "switching/kernels.py",
    "switching/adjoint.py",
    "switching/forward_pass.py",
    "switching/compiled_linalg.py",
    "switching/trust_region.py",
    "switching/faces.py",
    "switching/user_modes.py",
    "estimation/kernel_formulas.py",
    "estimation/filter_definition.py",
    "estimation/pose_filters.py",
    "estimation/self_calibrating.py",
    "estimation/kernels.py",
    "estimation/markov_kernels.py",
    "estimation/particle_kernels.py",
    "sim/epuck/formulas.py",
    "sim/epuck/compiled_turn.py",
    "sim/epuck/compiled_step.py",
)
