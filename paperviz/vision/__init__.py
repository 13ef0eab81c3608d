"""Vision: a virtual high-speed camera, self-window marker tracking, spline curvature, the straightness trigger.

From the tracker on, everything works on pixels alone (the same code runs on recorded
camera frames); the camera side renders the simulated sheet.

- camera: a pinhole camera as data, with named presets.
- markers: marker layouts as data, and where the dots are on the sheet model.
- render (+ render_kernels, numba): grey frames of the sheet as the virtual camera sees it.
- blob: the dark blob at a tracking window's middle, by a flood fill (numba).
- tracking/: the dots found and followed: detection, acquisition (cold starts), the order
  along an edge, the self-window tracker (+ its kernel), the baseline tracker.
- curvature: a natural cubic spline through an edge's dots, and its curvature.
- trigger: the straightness trigger.
- predictor: where a hidden dot is, from a template of the sheet and the dots still seen.
- pipeline: calibration, and frames in → edge bends, shape and trigger events out.
"""
