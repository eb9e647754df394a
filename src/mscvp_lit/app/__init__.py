"""The Hydra app (``python -m mscvp_lit``), apart from the library it runs.

``main``: entry and exit policy; ``run``: the wiring from a config to a finished run; ``record``: the run's
record (progress, ``metrics.json``, the objective); ``start``: the weights a run starts from; ``messages``:
errors translated for the user; ``context``: what the app asks of Hydra's runtime; ``logs``: log files
and warnings; ``run_guards``: the run dir's checks and record; ``preflight``: the inputs checked before
training; ``interrupts``: Ctrl-C and SIGTERM; ``run_summary`` / ``sweep_report``: what is printed at the end.
"""
