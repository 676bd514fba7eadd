"""Sub-commands that run closed-loop simulations (filled in by the simulator modules)."""

from __future__ import annotations


def add_commands(sub) -> None:
    """Register ``simulate``, ``reproduce`` and ``scenarios`` on the sub-parser set."""
    return None
