"""Utilities every stage shares: errors, limits, atomic output, progress, JSON files, results,
OpenImageIO loading, the HTML report writer and the environment report. No science here."""
