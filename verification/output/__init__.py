"""Writing results: atomic files and JSON, plots (Agg backend), progress bars."""
