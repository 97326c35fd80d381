"""The real-time 1-step genetic algorithm over the redundant joints."""

from multipreview.ga.base import GAConfig, GAResult, GeneticAlgorithm, Peak, Population
from multipreview.ga.operators import (
    BlendCrossover,
    Crossover,
    GaussianMutation,
    Mutation,
    Selection,
    TournamentSelection,
    clearing,
)

__all__ = [
    "BlendCrossover",
    "Crossover",
    "GAConfig",
    "GAResult",
    "GaussianMutation",
    "GeneticAlgorithm",
    "Mutation",
    "Peak",
    "Population",
    "Selection",
    "TournamentSelection",
    "clearing",
]
