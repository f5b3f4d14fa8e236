"""The fingerprint store: spectra in a SQLite file, fingerprints derived at query time."""

from .sqlite import SCHEMA_VERSION, Store, StoredShape

__all__ = ["SCHEMA_VERSION", "Store", "StoredShape"]
