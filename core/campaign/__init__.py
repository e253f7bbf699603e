"""Measurement campaigns: one campaign file → library, calibration and report (``urushi batch``).

:mod:`.spec` reads and validates the campaign file, :mod:`.steps` turns it into steps (plain
commands on files, keyed by the hash of their inputs and options), :mod:`.run` runs them on
local processes or a Dask cluster and keeps their state so that a rerun does only what changed
or failed, and :mod:`.assemble` writes the library, calibration, report and ``batch.json``.
docs/campaign.md describes the file and the outputs.
"""
