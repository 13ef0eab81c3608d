"""What the browser shows of a trial, computed without any web code: the sheet coloured by
curvature, the camera image with what vision found drawn on it, compact display frames
(display.py, the one builder of them), the bend series the plots draw (bends.py) and the
live plots' history (plots.py), and the clock that plays a trial at a chosen speed."""
