"""Baseline tracker: full-frame dot detection every frame (for comparison with the self-window tracker)."""

from __future__ import annotations

import numpy as np

from paperviz.vision.tracking.detect import detect
from paperviz.vision.tracking.settings import TrackerSettings, check_frame
from paperviz.vision.tracking.state import TrackResult, _MarkerState


class ConnectedComponentsTracker:
    """Baseline tracker: full-frame dot detection every frame, matched by nearest neighbour.

    Same interface and order rules as ``SelfWindowTracker``; each frame costs a whole
    frame's thresholds and connected-component labelling (≈3 ms instead of ≈40 µs).
    Detections are assigned greedily, closest pair first, to the markers' last
    positions (predicted ones for lost markers), within ``search_px / 2`` pixels.

    Parameters
    ----------
    initial_uv : (M, 2) float64
        Starting positions in pixels ``(u, v)``, ordered along the edge.
    settings : TrackerSettings
    """

    def __init__(self, initial_uv: object, settings: TrackerSettings = TrackerSettings()) -> None:
        self._state = _MarkerState(initial_uv, settings)
        self._settings = settings

    @property
    def settings(self) -> TrackerSettings:
        return self._settings

    def update(self, frame: np.ndarray) -> TrackResult:
        """Detect dots in the whole frame and match them to the markers (see ``SelfWindowTracker.update``)."""
        frame = check_frame(frame, self._settings.frame_shape)
        st = self._state
        m = st.count
        nu, nv = list(st.u), list(st.v)
        nfound = [False] * m
        jump = [0.0] * m
        centres = detect(frame, self._settings)
        if len(centres):
            prev = np.array([(st.u[i], st.v[i]) if st.found[i] else st.predicted(i) for i in range(m)])
            dist = np.linalg.norm(prev[:, None, :] - centres[None, :, :], axis=2)
            gate = self._settings.search_px / 2
            used = set()
            for flat in np.argsort(dist, axis=None):
                i, k = divmod(int(flat), len(centres))
                if dist[i, k] > gate:
                    break
                if nfound[i] or k in used:
                    continue
                nfound[i] = True
                used.add(k)
                nu[i], nv[i] = float(centres[k, 0]), float(centres[k, 1])
                jump[i] = float(dist[i, k])
        return st.finish(nu, nv, nfound, jump)
