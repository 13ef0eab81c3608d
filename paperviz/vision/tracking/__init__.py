"""Marker tracking on grey-level pixels: the printed dots found and followed frame to frame.

Everything here works on pixels only, so it runs on rendered and on recorded camera frames alike.

- settings: ``TrackerSettings`` (sizes in pixels, grey levels) and ``check_frame``.
- detect: thresholds of a window or a whole frame, and which blobs count as dots.
- acquire: cold starts: ``acquire`` (the dots anywhere in a frame) and ``acquire_edges``
  (several edges' dots, each assigned to its edge and ordered the way its known dots run).
- order: ``order_along_line``, the one ordering helper, and the order rules applied after each frame.
- state: ``TrackResult`` and the per-marker state every tracker keeps.
- self_window: ``SelfWindowTracker``, each dot searched for in a small window at its last position;
  kernel: its usual frame in one numba call.
- baseline: ``ConnectedComponentsTracker``, full-frame detection every frame, for comparison.
"""
