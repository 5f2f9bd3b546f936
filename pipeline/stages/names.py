"""The names of the stages' artifact kinds (``results/KIND/NAME/KEY``), in a module that imports
nothing: the stage graph (:mod:`.nodes`) names every node with them without loading the stages,
so a command loads only the stages it runs. Each stage module re-exports its own as ``STAGE``."""

from __future__ import annotations

BUILD = "build"
OPTIMIZE = "optimize"
SIMULATE = "simulate"
SWEEP = "sweep"
#: A sweep's stored chunks of seeds.
SWEEP_CHUNKS = "sweep-chunks"
DESIGN = "design"
#: A design over several numbers of markings.
DESIGN_SWEEP = "design-sweep"
REPLAY = "replay"
CLAIMS = "claims"
#: The claims' one group (``results/claims/sec3``).
CLAIMS_GROUP = "sec3"
REPORT = "report"
