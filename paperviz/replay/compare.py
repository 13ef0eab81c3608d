"""Two curvature traces on one time base: the second resampled onto the first's clock, their
difference, and the time between the two trigger firings.

Traces are a recording's measured bend of one edge over time (the camera's, calibrated to 3D;
or the simulator's truth when asked for). Where the second has no sample within `gap_s` of a
time (it had not started, it ended, or its camera lost the edge), the comparison is NaN there:
the difference is never made up from a line drawn across missing data.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from paperviz.replay.align import Alignment
from paperviz.studies.traces import resample


@dataclass(frozen=True)
class Comparison:
    """On the first recording's times time_s (K,): a (its trace), b (the second's, resampled at
    the aligned times), difference a − b; trigger_gap_s: the second's trigger minus the
    first's on the shared clock (positive: the second switched later), or None."""

    time_s: np.ndarray
    a: np.ndarray
    b: np.ndarray
    difference: np.ndarray
    trigger_gap_s: float | None

    @property
    def rms(self) -> float | None:
        """Root mean square of the difference where both have data, or None."""
        d = self.difference[np.isfinite(self.difference)]
        return float(np.sqrt(np.mean(d * d))) if len(d) else None


def compare(t_a: np.ndarray, y_a: np.ndarray, t_b: np.ndarray, y_b: np.ndarray, alignment: Alignment,
            trigger_a_s: float | None = None, trigger_b_s: float | None = None) -> Comparison:
    """The second trace (t_b, y_b) on the first's times t_a under alignment, and a − b."""
    t_a = np.asarray(t_a, dtype=np.float64)
    a = np.asarray(y_a, dtype=np.float64)
    b = resample(t_b, y_b, t_a + alignment.shift_s)
    gap = None
    if trigger_a_s is not None and trigger_b_s is not None:
        gap = float(alignment.a_time(trigger_b_s) - trigger_a_s)
    return Comparison(t_a, a, b, a - b, gap)
