"""Many transfers at once: launch windows, parameter studies and surveys.

* :mod:`.cases`: what one case is (target, departure date, a_c, method, sail) and its unique
  key; the date grid; cases grouped into continuation *chains*.
* :mod:`.store`: the SQLite result store (one row per case, written as each case finishes).
* :mod:`.runner`: runs chains in this process, on a local Dask cluster or on a remote Dask
  scheduler, warm-starting each case from the previous one in its chain.
* :mod:`.window`: launch-window scans with free-departure refinement of the best dates.
* :mod:`.studies`: flight time against a parameter (a_c), by continuation.

Units at this boundary: dates (TDB), days, mm/s^2. Dask is optional (the ``parallel`` extra);
without it everything runs serially in this process.
"""
