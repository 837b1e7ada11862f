"""Robot files shipped with the toolkit, URDF and MJCF (installed as ``redundancy.robots``)."""
