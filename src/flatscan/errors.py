"""Errors raised by flatscan."""

from __future__ import annotations

__all__ = ["ScanError"]


class ScanError(Exception):
    """A scan could not be processed.

    Raised by the pipeline so a batch can record the failure and go on with
    the other scans.

    Parameters
    ----------
    scan : str
        Name or folder of the scan.
    stage : str
        Pipeline stage that failed (``"read"``, ``"mesh"``, ``"geodesic"`` ...).
    cause : str or BaseException
        What went wrong; a message naming the file and the problem.

    Examples
    --------
    >>> from flatscan import ScanError
    >>> exc = ScanError("face", "read", FileNotFoundError("face/range.exr: file not found"))
    >>> str(exc), exc.stage
    ('face: read: face/range.exr: file not found', 'read')
    """

    def __init__(self, scan: str, stage: str, cause: str | BaseException):
        self.scan = str(scan)
        self.stage = str(stage)
        self.cause = cause
        super().__init__(f"{self.scan}: {self.stage}: {cause}")

    def __reduce__(self):
        # Picklable across process and Dask workers.
        return (ScanError, (self.scan, self.stage, str(self.cause)))
