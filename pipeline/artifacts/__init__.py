"""Versioned, content-addressed artifacts and their manifests."""

from .provenance import code_version, environment, git_state
from .store import (
    ArtifactInfo,
    ArtifactStore,
    ArtifactWriter,
    artifact_key,
    atomic_write_bytes,
    canonical_json,
    sha256_file,
)

__all__ = [
    "ArtifactInfo",
    "ArtifactStore",
    "ArtifactWriter",
    "artifact_key",
    "atomic_write_bytes",
    "canonical_json",
    "code_version",
    "environment",
    "git_state",
    "sha256_file",
]
