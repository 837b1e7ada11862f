"""Grid sweeps: the grid of starts, directions and lengths (``grid``), the robot a worker loads
(``robot``), a run's checks (``check``), the resumable table (``table``) and its manifest
(``manifest``), the executors that run the jobs (``executors``), and the sweep itself (``run``)."""
