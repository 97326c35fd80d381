"""Preview control: no preview, single and multi preview, and a global reference."""

from multipreview.preview.base import Controller, ControlOutput, ControlState, Gains
from multipreview.preview.global_reference import GlobalPlan, GlobalReference, plan_global
from multipreview.preview.multi_preview import MultiPreview, SinglePreview
from multipreview.preview.no_preview import NoPreview

#: The four controllers of ``multipreview compare``, by name.
CONTROLLERS = {c.name: c for c in (NoPreview, SinglePreview, MultiPreview, GlobalReference)}

__all__ = [
    "CONTROLLERS",
    "ControlOutput",
    "ControlState",
    "Controller",
    "Gains",
    "GlobalPlan",
    "GlobalReference",
    "MultiPreview",
    "NoPreview",
    "SinglePreview",
    "plan_global",
]
