"""Closed-loop simulation: the loop, the run record, and its summary."""

from multipreview.simulation.config import SimulationConfig
from multipreview.simulation.loop import StartError, simulate
from multipreview.simulation.record import Embedded, Run
from multipreview.simulation.summary import SUMMARY_COLUMNS, summarize, summary_table

__all__ = [
    "SUMMARY_COLUMNS",
    "Embedded",
    "Run",
    "SimulationConfig",
    "StartError",
    "simulate",
    "summarize",
    "summary_table",
]
