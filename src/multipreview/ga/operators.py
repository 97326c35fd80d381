"""GA operators on real-valued genes (the redundant joint values [rad]).

Each operator is a small class with one method, so a user can swap one in
(``GeneticAlgorithm(..., crossover=MyCrossover())``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import NDArray

from multipreview.errors import MultipreviewError
from multipreview.kernels.clearing import clearing

__all__ = [
    "BlendCrossover",
    "Crossover",
    "GaussianMutation",
    "Mutation",
    "Selection",
    "TournamentSelection",
    "clearing",
]


class Selection(ABC):
    """Chooses parent indices from fitness values."""

    @abstractmethod
    def select(
        self, fitness: NDArray[np.float64], count: int, rng: np.random.Generator
    ) -> NDArray[np.intp]:
        """``count`` parent indices ``(count,)``; -inf fitness loses to any finite one."""


class TournamentSelection(Selection):
    """The fittest of ``size`` individuals drawn uniformly."""

    def __init__(self, size: int = 2) -> None:
        """Args: size: tournament size, >= 1."""
        if size < 1:
            raise MultipreviewError(f"tournament size must be >= 1, got {size}")
        self.size = size

    def select(
        self, fitness: NDArray[np.float64], count: int, rng: np.random.Generator
    ) -> NDArray[np.intp]:
        """Tournament winners ``(count,)``."""
        draws = rng.integers(0, fitness.size, size=(count, self.size))
        return np.asarray(draws[np.arange(count), np.argmax(fitness[draws], axis=1)])


class Crossover(ABC):
    """Makes children genes from pairs of parents."""

    @abstractmethod
    def cross(
        self, a: NDArray[np.float64], b: NDArray[np.float64], rng: np.random.Generator
    ) -> NDArray[np.float64]:
        """Children ``(P, k)`` from parents ``a, b: (P, k)``."""


class BlendCrossover(Crossover):
    """BLX-alpha: each gene uniform on the parents' interval widened by alpha on each side."""

    def __init__(self, alpha: float = 0.3, rate: float = 0.9) -> None:
        """Args: alpha: widening >= 0; rate: probability that a pair is crossed."""
        if alpha < 0 or not 0 <= rate <= 1:
            raise MultipreviewError(f"need alpha >= 0 and 0 <= rate <= 1, got {alpha}, {rate}")
        self.alpha, self.rate = alpha, rate

    def cross(
        self, a: NDArray[np.float64], b: NDArray[np.float64], rng: np.random.Generator
    ) -> NDArray[np.float64]:
        """BLX-alpha children; uncrossed pairs give a copy of ``a``."""
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        span = hi - lo
        child = rng.uniform(lo - self.alpha * span, hi + self.alpha * span)
        keep = rng.random(a.shape[0]) >= self.rate
        child[keep] = a[keep]
        return np.asarray(child)


class Mutation(ABC):
    """Perturbs genes within their bounds."""

    @abstractmethod
    def mutate(
        self,
        Z: NDArray[np.float64],
        lower: NDArray[np.float64],
        upper: NDArray[np.float64],
        rng: np.random.Generator,
    ) -> NDArray[np.float64]:
        """Mutated copy of ``Z: (P, k)``, clipped to the bounds."""


class GaussianMutation(Mutation):
    """Adds N(0, (scale * range)^2) to each gene with probability ``rate``."""

    def __init__(self, scale: float = 0.03, rate: float = 0.5) -> None:
        """Args: scale: std as a fraction of each gene's range; rate: per-gene probability."""
        if scale <= 0 or not 0 <= rate <= 1:
            raise MultipreviewError(f"need scale > 0 and 0 <= rate <= 1, got {scale}, {rate}")
        self.scale, self.rate = scale, rate

    def mutate(
        self,
        Z: NDArray[np.float64],
        lower: NDArray[np.float64],
        upper: NDArray[np.float64],
        rng: np.random.Generator,
    ) -> NDArray[np.float64]:
        """Gaussian mutation, clipped."""
        hit = rng.random(Z.shape) < self.rate
        noise = rng.normal(0.0, self.scale, Z.shape) * (upper - lower)
        return np.asarray(np.clip(Z + hit * noise, lower, upper))
