"""Every compiled (numba) kernel of multipreview, in one package.

- :mod:`~multipreview.kernels.model`: the chain of a Pinocchio model as arrays;
- :mod:`~multipreview.kernels.kinematics`: forward kinematics, Jacobian columns,
  ``log3`` / ``Jlog3``;
- :mod:`~multipreview.kernels.linalg`: small dense solves, Householder null space,
  singular values;
- :mod:`~multipreview.kernels.chart`: the redundancy chart's Newton solve, batched;
- :mod:`~multipreview.kernels.distance`: closed-form capsule-obstacle distances, and
  the link hulls' (:mod:`~multipreview.kernels.hull`: GJK);
- :mod:`~multipreview.kernels.amsip`: the fused AMSIP evaluator pass per configuration;
- :mod:`~multipreview.kernels.clearing`: clearing niching of the GA;
- :mod:`~multipreview.kernels.peaks`: the GA's peaks with their hill-valley tests;
- :mod:`~multipreview.kernels.path`: a constant-orientation hand path as arrays, its positions;
- :mod:`~multipreview.kernels.transition`: the transition check of a move, and its points;
- :mod:`~multipreview.kernels.planning`: the global reference's DP step with checked moves;
- :mod:`~multipreview.kernels.control`: the control law (Eqs. 27-28, the barriers, NNLS);
- :mod:`~multipreview.kernels.cache`: numba's cache of these, a directory per version of
  the sources (numba checks a kernel against its own file only); this package imports
  every kernel module inside it.

Inputs travel as flat :class:`typing.NamedTuple` s of arrays (a problem, built once
by the Python wrapper) and scratch NamedTuples built once per batch or thread
chunk, never as numbered tuples. Outside this package only
:class:`multipreview.chart.FastChart`, :mod:`multipreview.evaluator.fast`,
:mod:`multipreview.preview.compiled` and the GA's thin wrappers call kernels.

Every kernel is compiled with ``nogil=True``: called from Python it releases the
GIL, so that a thread (the split's previewer, :mod:`multipreview.preview.threaded`)
runs beside it.

Kernels that allocate nothing (every per-row kernel and its helpers) are compiled
with :data:`NO_NRT`: without numba's reference counting. Each array taken out of a
NamedTuple otherwise costs an atomic increment and decrement, and per row these
made the split kernels 1.3-1.8 times slower than the monolithic ones they replace;
without them they are faster. Scratch constructors and batch loops (which
allocate, or run in parallel) keep it.

The chart kernel's status codes are defined here once; they equal
:class:`multipreview.chart.IKStatus` (a test holds them so).
"""

from __future__ import annotations

import importlib
import pkgutil
from typing import Any

from multipreview.kernels import cache

#: Chart status codes of the compiled solver (= ``multipreview.chart.IKStatus``).
CONVERGED, JOINT_LIMIT, NO_CONVERGENCE = 0, 1, 2

#: Obstacle kinds of the distance kernels (:mod:`~multipreview.kernels.distance`,
#: :mod:`~multipreview.kernels.hull`); ``OBS_OTHER`` (a mesh) is left to Coal.
OBS_BOX, OBS_SPHERE, OBS_CAPSULE, OBS_CYLINDER, OBS_OTHER = 0, 1, 2, 3, -1

#: A kernel call's budget of rows when there is none (``WorkCounter.budget``; passed to a
#: kernel as ``np.int64``: a literal argument would compile another signature).
NO_BUDGET = 2**62

#: ``njit`` options of a kernel that allocates nothing: no reference counting
#: (``_nrt`` is numba's flag for it).
NO_NRT: dict[str, Any] = {"_nrt": False}

# numba picks each kernel's cache directory as it is decorated: every module of this
# package is imported here, inside this version's directory (kernels/cache.py)
with cache.located():
    for _module in pkgutil.iter_modules(__path__):
        importlib.import_module(f"{__name__}.{_module.name}")
