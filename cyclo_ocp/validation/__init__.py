"""Validation against the paper: published figures as rows, replays, and calibrations."""

from .rows import Row, evaluate_rows, fig16_rows, markdown_table, registered_rows, rotor_rows

__all__ = ["Row", "evaluate_rows", "fig16_rows", "markdown_table", "registered_rows", "rotor_rows"]
