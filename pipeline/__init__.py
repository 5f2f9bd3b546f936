"""beamtrack's library: trajectory tracking among landmarks and binary sensor beams.

The core sub-packages (``geometry``, ``estimation``, ``control``, ``robots``, ``sim``) are pure:
numpy arrays in, numpy arrays or frozen dataclasses out, no files, no printing, no global state.
``io``, ``artifacts`` and ``stages`` form the I/O shell used by the command line.
"""

__version__ = "0.1.0"
