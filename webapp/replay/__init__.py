"""The replay page: recorded trials played side by side, one viser scene per page.

views.py      a link's state parked under a token; a viser server of its own per page once it connects
opened.py     what pages open (a recording as a side), opened once and shared
page.py       ReplayPage: the parts put together, what is open (A, B, alignment), the drawing loop
recordings.py the sessions' list and filters, A and "Compare with", a session opened as a side
playback.py   the Player folder (timeline, play, steps, speed, loop) and the Alignment folder
simulated.py  B as a simulation: with A's parameters, or fitted to A (a fit job followed)
plots.py      the bend comparison and joints charts (series from paperviz.replay.series)
"""
