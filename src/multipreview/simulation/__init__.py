"""Closed-loop simulation: the loop, the run record, and its summary."""

from multipreview.simulation.config import SimulationConfig
from multipreview.simulation.loop import simulate
from multipreview.simulation.record import Run
from multipreview.simulation.summary import SUMMARY_COLUMNS, summarize, summary_table

__all__ = ["SUMMARY_COLUMNS", "Run", "SimulationConfig", "simulate", "summarize", "summary_table"]
