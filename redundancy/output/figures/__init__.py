"""The matplotlib figures: a run's and a path's laws (``runs``), the trade-off, the suite's
paths, the laws' curves, the receding horizon's figure, and the canvas, plane and ticks they
share."""
