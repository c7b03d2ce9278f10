"""Benchmarks and checks that are scripts, not tests: each prints ratios against a baseline run in
the same process (interleaved pairs, min and median) after checking that what it timed computed
the right answer (check.py). Run one as `python -m blindgrasp.bench.<name>`:

    radau    monolithic IDAS vs scipy's Radau on the same equations (paper_2d)
    anchor   paper_2d's integration vs the hand-derived DAE of the same system
    run      the whole `blindgrasp run`: cold cache, warm cache, jit=false
    run3d    the whole `blindgrasp run` of the three 3-D scenarios
    contact  Coulomb contacts against the rolling run
    events   contact events independent of the output interval (the mu table)
    cosim    the co-simulation against the monolithic integration
    mujoco   the MuJoCo plant + controller FMU against the monolithic IDAS run
    fmu      one controller round trip through the exported FMU
    sweep    sweep throughput and the per-case overhead, pool and Dask
    asan     memory safety of the generated FMI wrappers (ASan / valgrind)
"""
