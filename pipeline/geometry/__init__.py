"""Beams, crossing detection, swap lines and cyclic order (paper secs. II and III)."""

from .beams import BEAM_KINDS, Beam, BeamKind, lines_array
from .crossings import Crossing, detect_crossings
from .swaplines import apply_swap, cyclic_order, swap_lines, swap_pairs

__all__ = [
    "BEAM_KINDS",
    "Beam",
    "BeamKind",
    "Crossing",
    "apply_swap",
    "cyclic_order",
    "detect_crossings",
    "lines_array",
    "swap_lines",
    "swap_pairs",
]
