"""Sweeps: the grid of starts, directions and lengths (``grid``) or given paths
(``path_sweep``), the settings every run shares (``settings``), the robot a worker loads
(``robot``), one job's run and row (``job``), a row's checks (``check``), the resumable
table (``table``) and its manifest (``manifest``), the executors that run the jobs
(``executors``), and the sweep itself (``run``)."""
