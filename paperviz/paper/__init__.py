"""The paper sheet: spec, model, state, solver, creases and shapes."""

from paperviz.paper.spec import PRESETS, PaperSpec, paper_preset
from paperviz.paper.model import SheetModel, build_model
from paperviz.paper.state import SheetState
from paperviz.paper.control import GripControl, Keyframes

__all__ = [
    "PRESETS",
    "PaperSpec",
    "paper_preset",
    "SheetModel",
    "build_model",
    "SheetState",
    "GripControl",
    "Keyframes",
]
