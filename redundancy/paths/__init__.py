"""Desired task paths: where the end effector should be at each instant.

A path gives the desired position [m], velocity [m/s] and acceleration [m/s^2]
of the task's position coordinates at any time, starts at the start posture's
end-effector position and ends at rest.
"""
