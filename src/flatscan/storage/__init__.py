"""Object storage: fsspec URLs (``s3://``, ``gs://``, ``az://``, ``memory://``) where a path is accepted.

* :mod:`~flatscan.storage.urls`: which strings are URLs, their filesystem
  (a missing fsspec package names the extra to install), errors naming the URL;
* :mod:`~flatscan.storage.mirror`: URLs <-> paths of a local mirror, so that the
  code validating a scan on disk validates one on a bucket unchanged;
* :mod:`~flatscan.storage.transfer`: listings with sizes and ETags, downloads,
  and result prefixes uploaded with their ``run.json`` marker last.

Credentials come from the store's own configuration (``AWS_*`` variables
including ``AWS_ENDPOINT_URL``, ``~/.aws``, instance roles) and a batch's
``storage_options:``; flatscan never prints, logs or writes them.
"""

from flatscan.storage.mirror import Mirror, default_mirror, url_of, urls_in_text
from flatscan.storage.urls import StorageError, canonical, filesystem, is_url, join_url, local_path, storage_error

__all__ = ["Mirror", "StorageError", "canonical", "default_mirror", "filesystem", "is_url", "join_url", "local_path",
           "storage_error", "url_of", "urls_in_text"]
