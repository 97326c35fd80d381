"""Preview control: no preview, single and multi preview, and a global reference."""

from multipreview.peers.config import PEER_OPTION_TABLES
from multipreview.preview.base import (
    Controller,
    ControllerSettings,
    ControlOutput,
    ControlState,
    Gains,
)
from multipreview.preview.global_reference import (
    GlobalConfig,
    GlobalPlan,
    GlobalReference,
    plan_global,
)
from multipreview.preview.multi_preview import MultiPreview, PreviewConfig, SinglePreview
from multipreview.preview.no_preview import NoPreview, NoPreviewConfig
from multipreview.preview.sliced import SlicedConfig, SlicedPreview
from multipreview.preview.split import SplitConfig, SplitPreview

#: The controllers of ``multipreview compare``, by name.
CONTROLLERS: dict[str, type[Controller]] = {
    c.name: c for c in (NoPreview, SinglePreview, MultiPreview, GlobalReference)
}

#: Controllers built from those above, by name: run by name, not by default.
VARIANT_CONTROLLERS: dict[str, type[Controller]] = {
    c.name: c for c in (SplitPreview, SlicedPreview)
}

#: The ``[controller.NAME]`` tables of a scenario file and the settings each holds.
OPTION_TABLES: dict[str, type] = {
    "no_preview": NoPreviewConfig,
    "preview": PreviewConfig,
    "global": GlobalConfig,
    "split": SplitConfig,
    "sliced": SlicedConfig,
    **PEER_OPTION_TABLES,
}

__all__ = [
    "CONTROLLERS",
    "OPTION_TABLES",
    "VARIANT_CONTROLLERS",
    "ControlOutput",
    "ControlState",
    "Controller",
    "ControllerSettings",
    "Gains",
    "GlobalConfig",
    "GlobalPlan",
    "GlobalReference",
    "MultiPreview",
    "NoPreview",
    "NoPreviewConfig",
    "PreviewConfig",
    "SinglePreview",
    "SlicedConfig",
    "SlicedPreview",
    "SplitConfig",
    "SplitPreview",
    "plan_global",
]
