"""Vision: a virtual high-speed camera, self-window marker tracking, spline curvature, the straightness trigger."""
