"""The simulation under resolved acceleration control: desired lines, the
controller, the integrators, the loop (plain and compiled) and its metrics."""
