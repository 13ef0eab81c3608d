"""Studies: many trials run to answer one question, computed without drawing or printing.

- experiment: the Monte Carlo success rate of each trigger mode, beside the seed paper's.
- window: the switching window, how early or late a straight-edge switch may come.
- fit/: the simulator's parameters fitted to a recording (what is fitted, the target, the
  objective, the fit itself).
- executors: where their trials run (local processes, or Ray tasks on a cluster).
- traces: a bend trace resampled onto another's times (the fit's comparison, the replay's).
- figures: every chart paperviz draws (matplotlib, imported only to draw), called by the
  CLI and by paperviz.replay.export.
"""
