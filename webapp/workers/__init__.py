"""Where simulations run for the server: worker processes and their handles.

worker.py   the worker process's command loop (`worker_main`: start, pause, step, speed, stop,
            a headless run) and `SimWorker`, the server's handle on one local process
actor.py    `RayWorker`: the same command loop as a Ray actor on a cluster, the same handle

The pool that hands them out (at most one simulation per core) is webapp/simulations.py; the
live tabs (webapp/live/) and the API's runs (webapp/runs.py) take workers from it.
"""
