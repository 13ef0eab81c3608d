"""The simulator: one trial of a robot hand bending a sheet under a camera, closed loop.

- config.py: `TrialConfig`, a trial's parameters as plain data, and their limits (imports
  nothing of the simulator: the CLI, the API and the studies import it directly);
- options.py: `RunOptions`, those parameters as a user gives them (command line, JSON);
- setup.py: `TrialSetup`, what a config gives before the trial starts (sheet, program, rig,
  grip, camera, calibration), and `calibration_for`;
- assembly.py: `assemble`, a setup's parts: the starting sheet and the stages, wired;
- stages/: the stages of the loop, one small object each (see its docstring);
- trial.py: `Trial`, the loop over the stages, yielding frames and ending in a result;
- frames.py: `TrialFrame` and its events, the snapshot that leaves the trial at every frame;
- result.py: `TrialResult` and `judge`, which names a trial's failure;
- template.py: the predictive mode's template, from the nominal sheet's runs;
- run.py: `make_trial` / `run_trial`, a trial with what its mode needs (the predictor);
- what_if.py: the what-if presets, one change each to a nominal trial showing a failure.

Recording a trial's log sits above both this and paperviz.log: paperviz.recording.
"""
