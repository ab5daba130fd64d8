"""Sweeps at scale: many closed-loop runs over occupant populations, path drift and design
choices, on Dask distributed, resumable, one Parquet row a case (see the README, "Sweeps").

``load_sweep(SWEEP.toml)`` -> :class:`~design.sweep.spec.Sweep`; ``run_sweep(sweep, DIR)`` runs
it; ``sweep_report(DIR, folder)`` gives the summary table and writes the plots.
"""
