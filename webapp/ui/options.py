"""A trial's parameter widgets, made from `paperviz.sim.options.RunOptions`: a choice is a
dropdown of its Literal's values, an integer a number box within the field's bounds, a float
a slider. What a page adds of its own (a label, a hint, a slider's narrower range and step)
is in `WIDGETS`, once for every page; the bounds, choices and units are the model's."""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Iterable, Mapping

import annotated_types
import viser

from paperviz.sim.options import RunOptions, choices


@dataclasses.dataclass(frozen=True)
class Widget:
    """How a page shows one RunOptions field.

    label: the widget's name on the page; hint: its tooltip ("{unit}" is replaced by the
    field's unit); span: a slider's range (in the field's unit), which must lie within the
    field's bounds (a page offers the useful part); step: a slider's or a number box's step;
    none_label: a nullable choice's name for None ("usual")."""

    label: str
    hint: str | None = None
    span: tuple[float, float] | None = None
    step: float | None = None
    none_label: str | None = None


WIDGETS: dict[str, Widget] = {
    "scenario": Widget("Operation", "two hands: D→C→B→C→A (t1, t2); one hand: D→E→C→A (t; the seed's "
                                    "D→C→E→A, its C too brief to count here)"),
    "paper": Widget("Paper"),
    "orientation": Widget("Gripped edge", "which edge lies along x (α); usual: short for two hands, long for one",
                          none_label="usual"),
    "stiffness_factor": Widget("Bending stiffness ×", "scales the paper's bending rigidity (copy paper ≈ 3×10⁻⁴ N·m)",
                               span=(0.3, 3.0), step=0.05),
    "trigger": Widget("Trigger", "vision: the camera; predictive: the camera, a hidden dot taken from the sheet "
                                 "model; open-loop: fixed times; oracle: true curvature"),
    "noise_sigma": Widget("Camera noise σ", "{unit} of sensor noise", span=(0.0, 20.0), step=0.5),
    "seed": Widget("Seed", step=1),
}


def bounds(field: str) -> tuple[float | None, float | None]:
    """A numeric field's (lowest, highest) allowed value from the model's ge/le (None: open)."""
    lo = hi = None
    for m in RunOptions.model_fields[field].metadata:
        if isinstance(m, annotated_types.Ge):
            lo = m.ge
        elif isinstance(m, annotated_types.Le):
            hi = m.le
    return lo, hi


def unit(field: str) -> str:
    """The field's unit (its json_schema_extra "unit"), "" for a plain number or a choice."""
    extra = RunOptions.model_fields[field].json_schema_extra
    return extra.get("unit", "") if isinstance(extra, dict) else ""


def _check_spans() -> None:
    """A page's slider never offers a value the model refuses."""
    for field, w in WIDGETS.items():
        if w.span is not None:
            lo, hi = bounds(field)
            if (lo is not None and w.span[0] < lo) or (hi is not None and w.span[1] > hi):
                raise ValueError(f"the {field} slider's span {w.span} leaves the model's bounds ({lo}, {hi})")


_check_spans()


class OptionWidgets:
    """Widgets for some RunOptions fields, added to `gui` in the order given (inside
    whatever folder is open).

        w = OptionWidgets(gui, ("paper", "seed"), initial={"paper": "A4"}, hints=False)
        w["seed"]                  # the viser handle of a field's widget
        w.values()                 # {"paper": "A4", "seed": 0}: the widgets' values as the model's
        w.options(occlusion=None)  # a validated RunOptions (pydantic's ValidationError if not)
        w.set("stiffness_factor", 5.0)   # set a widget from a value (clipped into its span)
        w.add(gui, "seed")         # one more field, after a widget the page added itself

    initial: a field's first value (default the model's); hints: show WIDGETS' tooltips."""

    def __init__(self, gui: viser.GuiApi, fields: Iterable[str], initial: Mapping[str, Any] | None = None,
                 hints: bool = True) -> None:
        initial = dict(initial or {})
        self.hints = hints
        self.handles: dict[str, Any] = {}
        for field in fields:
            self.add(gui, field, initial.get(field, RunOptions.model_fields[field].default))

    def add(self, gui: viser.GuiApi, field: str, value: Any = None) -> Any:
        """One more field's widget, added where the page is now (after a widget of its own);
        value: its first value (None: the model's default). Returns its handle."""
        if value is None and field not in self.handles:
            value = RunOptions.model_fields[field].default
        self.handles[field] = self._add(gui, field, value, self.hints)
        return self.handles[field]

    def __getitem__(self, field: str) -> Any:
        return self.handles[field]

    @staticmethod
    def _add(gui: viser.GuiApi, field: str, value: Any, hints: bool) -> Any:
        w = WIDGETS[field]
        hint = w.hint.format(unit=unit(field)) if hints and w.hint else None
        names = choices(field)
        if names:
            options = ((w.none_label,) if w.none_label else ()) + names
            shown = w.none_label if value is None else value
            return gui.add_dropdown(w.label, options, initial_value=shown, hint=hint)
        lo, hi = bounds(field)
        if RunOptions.model_fields[field].annotation is int:
            return gui.add_number(w.label, int(value), min=lo, max=hi, step=w.step or 1, hint=hint)
        span_lo, span_hi = w.span if w.span is not None else (lo, hi)
        return gui.add_slider(w.label, span_lo, span_hi, w.step, float(value), hint=hint)

    def value(self, field: str) -> Any:
        """A widget's value as the model takes it (a none_label is None; a slider a float)."""
        raw = self.handles[field].value
        w = WIDGETS[field]
        if choices(field):
            return None if w.none_label is not None and raw == w.none_label else raw
        if RunOptions.model_fields[field].annotation is int:
            return raw  # 3 or 3.0; the model refuses 3.5
        return float(raw) if isinstance(raw, (int, float)) and not isinstance(raw, bool) else raw

    def values(self) -> dict[str, Any]:
        return {field: self.value(field) for field in self.handles}

    def options(self, **more: Any) -> RunOptions:
        """The widgets' values and `more` (other fields), checked by the model."""
        return RunOptions.model_validate({**self.values(), **more})

    def set(self, field: str, value: Any) -> None:
        """Show a value in a field's widget (a slider's kept within its span)."""
        handle, w = self.handles[field], WIDGETS[field]
        if choices(field):
            handle.value = w.none_label if value is None and w.none_label is not None else value
        elif RunOptions.model_fields[field].annotation is int:
            handle.value = int(value)
        else:
            lo, hi = (w.span if w.span is not None else bounds(field))
            v = float(value)
            handle.value = min(max(v, lo if lo is not None else -math.inf), hi if hi is not None else math.inf)
