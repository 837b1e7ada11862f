"""What every stage may use: files written whole, finite JSON and CSV, folder locks, output paths
checked before work, the progress bar, the sample and node budgets, numba entry points."""
