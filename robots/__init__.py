"""URDF files shipped with the toolkit (installed as ``redundancy.robots``)."""
