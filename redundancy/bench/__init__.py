"""The benchmark of redundancy resolution: many arms, many paths, every law ranked against
the whole-path optimum (``redundancy bench``).

- :mod:`~redundancy.bench.definition`: a benchmark definition (TOML: ``[[robots]]``, each
  with its ``[[robots.paths]]``) and the one shipped with the package, ``standard``;
- :mod:`~redundancy.bench.jobs`: one job per arm, path and law (and one optimum per path),
  each with a stable key, run in any process;
- :mod:`~redundancy.bench.optimum_cache`: each path's optimum stored on disk, keyed by a
  hash of the robot, the path and the settings, so a second run or a new law is scored
  without solving it again;
- :mod:`~redundancy.bench.leaderboard`: the ranking, per law over all runs and per arm;
- :mod:`~redundancy.bench.run`: the whole benchmark, resumable after a kill, on the local
  pool or a Dask cluster (the sweep's executors).
"""
