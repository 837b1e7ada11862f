"""Studies over many runs: the path suites, a study (laws x paths), grid
sweeps, their resumable table, executors and the stability map."""
