"""Control: what the hand is told to do, as data.

- program.py: phase programs (phases, their exits: after a time, or on a straight edge) and
  the runner that steps through one; the trigger modes.
- operations.py: the seed paper's two operations (two hands D → B → C → A, one hand
  D → C → E → A) as programs.
- scripted.py: the seed paper's simulation section as tables of control-point targets
  (`paperviz demo`), driving the sheet without the hand.
- oracle.py: the tracked edge's bend from the simulated dots, the `oracle` trigger's estimator.

"Control" means only this package: the solver's inputs (the pinned particles following
their trajectories) are `paperviz.paper.pinned`.
"""
