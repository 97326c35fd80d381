"""AMSIP evaluators: ``make_evaluator(robot, task, scene, backend="fast" | "reference")``."""

from multipreview.evaluator.base import (
    BACKENDS,
    Evaluation,
    Evaluator,
    LinkGeometry,
    LinkShape,
    link_shapes,
    make_evaluator,
)
from multipreview.evaluator.fast import FastEvaluator
from multipreview.evaluator.reference import ReferenceEvaluator

__all__ = [
    "BACKENDS",
    "Evaluation",
    "Evaluator",
    "FastEvaluator",
    "LinkGeometry",
    "LinkShape",
    "ReferenceEvaluator",
    "link_shapes",
    "make_evaluator",
]
