"""Jobs: what a command of the CLI runs, on top of numerics, devices, results and plots.

* :mod:`.scenario_run` — simulate a scenario and write its results folder (``run``);
* :mod:`.rig` — set up, calibrate, check and run the tank rig (``rig …``);
* :mod:`.studies` — the numerical studies (mixed materials);
* :mod:`.robust` — robustness to the tunnel width (``robust``), which drives closed loops.
"""
