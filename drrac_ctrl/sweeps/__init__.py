"""Sweeps: many runs of a scenario with what varies between them, on dask.distributed, into one table.

- :mod:`.spec`: the sweep file (base scenario, fixed changes, grids, seeded random draws) and its runs
- :mod:`.table`: the metrics of a run and the results table (CSV journal, Parquet)
- :mod:`.engine`: the runs on a local or existing dask cluster, FMUs shipped to the workers
- :mod:`.report`: the summary per scheme and the plots
- ``*.toml``: the shipped sweeps (``drrac sweep NAME``)
"""

from .spec import Run, Sweep, SweepError, load_sweep, parse_sweep, sweep_names

__all__ = ["Run", "Sweep", "SweepError", "load_sweep", "parse_sweep", "sweep_names"]
