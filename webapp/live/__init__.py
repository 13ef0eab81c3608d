"""The live demo: a simulation per browser tab, in a worker process, drawn in a Viser scene.

hub.py       LiveHub: a LiveSession per viser client, and the Broadcast of each tab's runs
             (what the other tabs may watch); it knows the sessions, they do not know it
session.py   LiveSession: one tab's buttons (Run, Pause, Step, Reset, What if…, Watch)
page.py      LivePage: the tab's widgets (the trial's from webapp/ui/options.py) and the
             validated start they ask for
channel.py   WorkerChannel: the tab's worker as a state machine (idle, starting, running, stopping)
feed.py      RunState (what a run has shown so far) and Broadcast (a tab's runs and the views
             subscribed to them)
view.py      RunView: draws a run into a tab's scene, camera image, plots and status line
plots.py     LivePlots: the bend and shape charts of a run's PlotHistory (readings in the
             legends, the bend range from the data, A–E on the shape axis)
legend.py    the page's words

The workers themselves (processes or Ray actors) are webapp/workers/; the pool that hands
them out is webapp/simulations.py.
"""
