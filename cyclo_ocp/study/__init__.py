"""Many solves: multi-start, sweeps over problem keys, Pareto fronts and vehicle comparisons.

- :mod:`.multistart`: one problem from K seeded guesses, the best verified optimum kept;
- :mod:`.sweep_file`: the sweep-file schema (base problem, axes, command) and its points;
- :mod:`.points`: one point run (solve or simulate) as a flat table row;
- :mod:`.cache`: points cached by a hash of the resolved problem and the code version;
- :mod:`.execute`: serial, local process pool, or a Dask cluster, with a progress bar;
- :mod:`.table`: the rows as CSV (and Parquet when pyarrow is importable);
- :mod:`.analysis`: crossovers between two bases along an axis, Pareto fronts;
- :mod:`.plots`: figures against the axes, crossover and Pareto plots.
"""
