"""The execution layer: where runs are evaluated (`executors`: serial, local processes, Dask) and how
a list of scenarios becomes jobs and results (`runs`: `run_many`, `run_into_folders`).

Used by the experiments, the tuning and the benchmarks alike; it knows nothing of what the runs are
for (tables, costs, figures).
"""
