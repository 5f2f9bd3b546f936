"""Versioned, content-addressed artifacts and their manifests."""

from .files import atomic_write_bytes, sha256_file
from .keys import artifact_key, canonical_json
from .provenance import code_version, environment, git_state
from .store import ArtifactInfo, ArtifactStore, ArtifactWriter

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
