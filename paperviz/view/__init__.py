"""What the browser shows of a trial, computed without any web code: the sheet coloured by
curvature, the camera image with what vision found drawn on it, compact display frames,
and the clock that plays a trial at a chosen speed."""
