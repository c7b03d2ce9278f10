"""Sweeps: many runs of one scenario over axes of parameters, threshold searches, on a process pool or
a Dask cluster, into one Parquet table. `Sweep.load(path).run(executor=...)` or `blindgrasp sweep`.

Engine (imports nothing of scenario files): axes.py (axes and sampling), threshold.py (bisection
plans), driver.py (the one code path), executors.py (pool, Dask), table.py (journal, Parquet).
Face: spec.py (the sweep file and its cases), check.py (the checks before any runs), case.py (one
case in a worker), run.py (Sweep.run), maps.py (figures), cli.py (the command).
"""
__all__ = ["Sweep", "is_sweep_file"]


def __getattr__(name):          # the CLI's parser imports blindgrasp.sweep.cli: no casadi for --help
    if name in __all__:
        from . import spec
        return getattr(spec, name)
    raise AttributeError(name)
