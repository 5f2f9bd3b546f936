"""matplotlib figures (Agg backend, no screen needed)."""

from .world import beam_from_dict, draw_world, schedule_figure

__all__ = ["beam_from_dict", "draw_world", "schedule_figure"]
