"""Fit the simulator to a recording: the trial parameters whose simulation matches it best.

A recording (a paperviz log, or a robot's ROS 2 bag converted by `paperviz.log.ros2`) holds
the bend of each tracked edge at every camera frame and when its hand switched. A
*candidate* is a trial with the recording's set-up (operation, paper, camera, noise, seed)
and trial values for the fitted parameters (`PARAMETERS`: bending, drag, grip_offset,
servo_latency, swing_time, curl). The fit finds the values that make the candidate's traces
and trigger times match the recording's (docs/fit.md):

- **Same commands.** A candidate's hand switches when the recording's did: each straight-
  edge phase ends at the recorded switch (the program run open loop with that phase length),
  so both sheets are driven alike for the whole trial and the traces differ only by the
  sheet's (and the hand's) response. Its camera still runs, and its own trigger fires when
  its camera sees the edge straighten: that time is compared with the recording's trigger.
- **Residuals.** Per tracked edge, the candidate's bend on the recording's frame times
  (`paperviz.studies.traces.resample`) minus the recorded bend, both clipped to ±BEND_CLIP_RAD;
  where the recording measured a bend and the candidate's camera did not, MISSING_RAD. Each
  over √K (K: the recording's measured samples), so their sum of squares is the mean square
  bend difference. Per switch the recording's vision trigger decided, TRIGGER_RAD_PER_S × the
  trigger-time difference, clipped to ±TRIGGER_REACH_S: one frame (2 ms) off weighs like
  0.01 rad of RMS bend over the whole trial, a trigger that jumps by a tracking loss at
  most like 0.25 rad.
- **Method.** `scipy.optimize.least_squares` (trust-region reflective, within each
  parameter's bounds) in scaled coordinates (each parameter over its `scale`), with a
  forward-difference Jacobian of step DIFF_STEP scales (far above the frame-level roughness
  of the objective), whose trials run in parallel on an Executor (local processes, or Ray
  tasks: `paperviz.studies.executors.open_executor`).
- **Uncertainty.** cov = s²·(JᵀJ)⁻¹ at the optimum, s² = Σr²/(m − n), inflated by the
  residuals' integrated autocorrelation (neighbouring frames are not independent): one
  standard error per parameter, given the model; it says nothing of the model's own error.

Deterministic: trials are seeded and the optimiser is deterministic, so the same recording
gives the same fit on any number of workers or a cluster. The library never prints;
progress(done, total) is called after every trial.

What lives where:

- `parameters`: what is fitted (`PARAMETERS`, `parse_params`).
- `target`: what it is fitted to (`Target`, `Switch`, `FitError`), as plain data; built from
  a recording file by `paperviz.replay.fit_target.target_of`, which reads the log (and
  converts a raw bag) a layer above the studies.
- `objective`: a candidate, its simulation and its residuals.
- `solve`: the fit itself (`fit`, `FitResult`).
- Its figure is `paperviz.studies.figures.plot_fit`.
"""
