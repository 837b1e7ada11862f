"""The study's report: its figures, its metrics table and one HTML page per path (``pages``, its
HTML tables in ``tables``)."""
