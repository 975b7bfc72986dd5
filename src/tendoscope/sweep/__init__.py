"""Design-study sweeps: many plant-plus-estimator runs over a grid, serially or on Dask.

- :mod:`~tendoscope.sweep.spec`: the TOML specification (settings, ``[grid]`` axes, task keys);
- :mod:`~tendoscope.sweep.plants`: the registry of plant simulators (estimators come from
  :mod:`tendoscope.estimation.registry`);
- :mod:`~tendoscope.sweep.task`: one task -> one result row (metrics);
- :mod:`~tendoscope.sweep.store`: the streamed, atomically rewritten result table;
- :mod:`~tendoscope.sweep.engine`: :func:`run_sweep` (serial, LocalCluster, existing cluster).

Heatmaps of the results: :mod:`tendoscope.plots.sweep`. Command: ``tendoscope sweep``.
"""
