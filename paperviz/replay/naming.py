"""How recordings are told apart in a list: the parameters a simulated one ran with beyond what
its label already says (operation, paper, trigger), and when a run was stored.

Two runs of "one-handed A4 vision" differ in their seed or in a parameter someone changed or
a fit found (stiffness ×1.13, drag ×0.9); those are named, the rest left at their defaults
is not, so a line stays short.
"""

from __future__ import annotations

import dataclasses
import datetime

from paperviz.sim.config import TrialConfig

IN_LABEL = ("scenario", "trigger", "paper")  # the session's label names these already
DEFAULTS = {f.name: f.default for f in dataclasses.fields(TrialConfig)}


def _value(v) -> str:
    return f"{v:.3g}" if isinstance(v, float) else str(v)


def parameters_text(config: dict | None) -> str:
    """The seed and every other TrialConfig field not at its default (factors as ×v), e.g.
    "seed 0" or "seed 3, stiffness ×1.13, servo_latency_s 0.004"; "" without a config."""
    if not config:
        return ""
    parts = [f"seed {config['seed']}"] if "seed" in config else []
    for name, default in DEFAULTS.items():
        if name in IN_LABEL or name == "seed" or name not in config:
            continue
        v = config[name]
        if isinstance(default, tuple) and isinstance(v, list):
            v = tuple(v)
        if v == default:
            continue
        parts.append(f"{name[:-len('_factor')]} ×{_value(v)}" if name.endswith("_factor") else f"{name} {_value(v)}")
    return ", ".join(parts)


def stored_text(mtime_s: float, now_s: float | None = None) -> str:
    """When a file was stored, in the server's local time: "03:14:05" today, "Dec 21 03:14"
    before."""
    when = datetime.datetime.fromtimestamp(mtime_s)
    today = datetime.datetime.fromtimestamp(now_s).date() if now_s is not None else datetime.date.today()
    return when.strftime("%H:%M:%S") if when.date() == today else when.strftime("%b %d %H:%M")
