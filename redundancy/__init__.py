"""redundancy: dynamic redundancy resolution of robot manipulators."""
