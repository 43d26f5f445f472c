"""Durable blob storage of record samples, one ``.npy`` file per record.

A blob is written to a temporary file in ``tmp/`` as its samples are read
(``BlobStore.stage``), then fsynced, renamed into place and its directory fsynced
(``BlobStore.adopt``) before the record's row is committed: a committed row always has
its samples. A blob without a row (the process died between the two) is harmless;
``sweep_orphans`` removes them.
"""

from service.storage.blobs import BlobStore, StagedSamples, StoredBlob

__all__ = ["BlobStore", "StagedSamples", "StoredBlob"]
