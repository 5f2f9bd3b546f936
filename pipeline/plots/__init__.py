"""matplotlib figures (Agg backend, no screen needed)."""

from .world import beam_from_dict, draw_world, tracking_figure

__all__ = ["beam_from_dict", "draw_world", "tracking_figure"]
