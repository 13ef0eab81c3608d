"""Set-ups that cannot succeed whatever the trigger, and why, said before a trial is run.

A page shows `known_failure(scenario, paper)` beside its controls, so nobody starts a trial
that fails for a reason no setting of the trigger changes and then wonders what went wrong.
Each entry is a measured fact (default settings, every trigger mode, seed 0).
"""

from __future__ import annotations

# (operation, paper) → why it fails. paper-sim one-handed, measured: the push reaches A
# (1.51 s) and the sheet falls back to D 47 ms later with the fixed times ("late"), the
# oracle's true curvature and the predictive camera ("wrong-final-shape"); with the plain
# camera the dot at the grip turns edge-on in the swing and is lost ("marker-lost").
KNOWN_FAILURES: dict[tuple[str, str], str] = {
    ("one-handed", "paper-sim"): (
        "One hand cannot do the 18 cm square (paper-sim): the push brings it to A, but it is too "
        "short and light to stay taut and falls back to D within 50 ms, whatever the trigger; the "
        "camera also loses the dot at the grip, which turns edge-on in the swing. Use two hands, "
        "or a real paper size."),
}


def known_failure(scenario: str, paper: str) -> str | None:
    """Why a trial of this operation on this paper fails with the default settings (None: it
    is not known to)."""
    return KNOWN_FAILURES.get((scenario, paper))
