"""The fingerprint store: spectra in a SQLite file, fingerprints derived at query time, identification of copies."""

from .identify import Candidate, Identification, identify
from .sqlite import SCHEMA_VERSION, Store, StoredShape

__all__ = ["SCHEMA_VERSION", "Candidate", "Identification", "Store", "StoredShape", "identify"]
