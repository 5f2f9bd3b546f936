"""Artifact keys: the SHA-256 of canonical JSON of what an artifact is computed from."""

from __future__ import annotations

import hashlib
import json
from typing import Any

from .provenance import code_version

KEY_LENGTH = 64  # hex digits of a SHA-256


def canonical_json(value: Any) -> bytes:
    """Canonical JSON: sorted keys, no spaces, UTF-8, finite floats only."""
    return json.dumps(
        value, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False
    ).encode("utf-8")


def artifact_key(stage: str, inputs: dict[str, str], params: dict[str, Any]) -> str:
    """SHA-256 (hex) of canonical JSON of (stage, input keys, parameters, code version)."""
    payload = {"stage": stage, "inputs": inputs, "params": params, "code": code_version()}
    return hashlib.sha256(canonical_json(payload)).hexdigest()


def is_key(name: str) -> bool:
    """Whether a directory name has the form of an artifact key (64 letters or digits)."""
    return len(name) == KEY_LENGTH and name.isalnum()
