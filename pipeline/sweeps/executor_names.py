"""The names of the sweeps' executors, without importing them (the command line offers them as
choices and must start fast): :data:`pipeline.sweeps.executors.EXECUTORS` has exactly these keys."""

from __future__ import annotations

#: ``serial`` (this process), ``processes`` (a local pool of worker processes), ``dask`` (a
#: dask.distributed cluster, local or given by address).
EXECUTOR_NAMES: tuple[str, ...] = ("serial", "processes", "dask")
