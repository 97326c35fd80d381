"""Scenario suites: generated scenes, feasibility labels, sweeps and their report.

- :mod:`multipreview.suite.generate`: random scenario + scene TOML pairs per robot.
- :mod:`multipreview.suite.feasibility`: ``feasible`` / ``infeasible`` / ``unknown`` labels
  from the global reference.
- :mod:`multipreview.suite.sweep`: every scenario x controller x seed, on a local process
  pool or a Dask cluster, resumable, into ``results.csv``.
- :mod:`multipreview.suite.report`: completion rates with Wilson intervals, box plots,
  paired comparisons.
"""

from multipreview.errors import MultipreviewError


class SuiteError(MultipreviewError):
    """A suite, sweep or report input is missing or malformed."""


__all__ = ["SuiteError"]
