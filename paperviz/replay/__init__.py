"""Replaying recorded trials, no web code (the replay page drives this):

recording.py  one recording opened: its bend series, phases, joints, timeline marks, frames
align.py      the timeline's marks and two recordings aligned at an event
compare.py    the second recording's bend on the first one's clock, and their difference
series.py     the replay page's plots as data: the comparison series and the joints
display.py    a simulated recording's 3D display frames (view.display's builder)
player.py     the clock: play, pause, step, loop, speed
export.py     the comparison as a picture for slides
fit_target.py what a fit of the simulator is fitted to, read from a recording
simulation_key.py  what names a simulation run once and reused: its parameters and the code
naming.py     how recordings are told apart in a list (their parameters, when stored)
framing.py    where the 3D view's camera stands to show given boxes whole
"""
