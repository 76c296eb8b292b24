"""SIL sweeps over parameter grids into SQLite: grid, database, executors, native binding, adaptive
refinement, outcome labels, throughput bench."""
