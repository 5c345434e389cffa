"""The HTML report over the results of one scan or of a batch (:mod:`flatscan.report.html`)."""
