"""Every compiled (numba) kernel of multipreview, in one package.

- :mod:`~multipreview.kernels.model`: the chain of a Pinocchio model as arrays;
- :mod:`~multipreview.kernels.kinematics`: forward kinematics, Jacobian columns,
  ``log3`` / ``Jlog3``;
- :mod:`~multipreview.kernels.linalg`: small dense solves, Householder null space,
  singular values;
- :mod:`~multipreview.kernels.chart`: the redundancy chart's Newton solve, batched;
- :mod:`~multipreview.kernels.distance`: closed-form capsule-obstacle distances;
- :mod:`~multipreview.kernels.amsip`: the fused AMSIP evaluator pass per configuration;
- :mod:`~multipreview.kernels.clearing`: clearing niching of the GA;
- :mod:`~multipreview.kernels.planning`: the global reference's DP step with checked moves.

Inputs travel as flat :class:`typing.NamedTuple` s of arrays (a problem, built once
by the Python wrapper) and scratch NamedTuples built once per batch or thread
chunk, never as numbered tuples. Outside this package only
:class:`multipreview.chart.FastChart`, :mod:`multipreview.evaluator.fast` and the
GA's thin wrappers call kernels.

The chart kernel's status codes are defined here once; they equal
:class:`multipreview.chart.IKStatus` (a test holds them so).
"""

from __future__ import annotations

#: Chart status codes of the compiled solver (= ``multipreview.chart.IKStatus``).
CONVERGED, JOINT_LIMIT, NO_CONVERGENCE = 0, 1, 2
