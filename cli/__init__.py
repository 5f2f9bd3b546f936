"""The ``beamtrack`` command line (typer): thin wrappers that parse, call the stages, print."""
