"""Temporary: the range pipeline lives in :mod:`flatscan.run` (removed below in this merge)."""

from flatscan.run import STAGES, process_scan

__all__ = ["STAGES", "process_scan"]
