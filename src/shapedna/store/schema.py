"""The store file: its schema, the migrations from older versions, and opening it.

A store opened for writing is created when missing or empty and migrated to
:data:`SCHEMA_VERSION`; one opened read-only (``readonly=True``, for the commands
that only read) is never written to — no schema, no migration, no WAL pragma —
and is read as the version it is.  Anything that is not a shapedna store — not
an SQLite file, damaged, truncated, someone else's database, a newer schema — is
refused with a :class:`~shapedna.errors.StoreError` that names the file.
"""

from __future__ import annotations

import logging
import sqlite3
from pathlib import Path

from ..errors import StoreError

__all__ = ["PACKED_TABLE", "SCHEMA_VERSION", "connect", "spectra_columns", "store_error", "table_names"]

#: 2 added the error estimates, 3 the write counter ('generation' in meta), 4 the reading recipe,
#: 5 the query snapshot (table 'packed', see :mod:`.snapshot`), 6 the shape's facts (``facts``: JSON of
#: ``Spectrum.polyhedral`` and ``corner_term``; ``'{}'`` for rows stored before).
SCHEMA_VERSION = 6

logger = logging.getLogger(__name__)

#: Page size of a new store file (an existing one keeps its own; ``VACUUM`` outside WAL mode converts it).
PAGE_SIZE = 65536

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS spectra (
    id INTEGER PRIMARY KEY,
    name TEXT NOT NULL,
    source TEXT NOT NULL,
    content_hash TEXT NOT NULL,
    degree INTEGER NOT NULL,
    boundary TEXT NOT NULL,
    k INTEGER NOT NULL,
    dim INTEGER NOT NULL,
    n_dofs INTEGER NOT NULL,
    measure REAL NOT NULL,
    n_components INTEGER NOT NULL,
    has_boundary INTEGER NOT NULL,
    eigenvalues BLOB NOT NULL,
    solver TEXT NOT NULL,
    timings TEXT NOT NULL,
    notes TEXT NOT NULL,
    tags TEXT NOT NULL,
    version TEXT NOT NULL,
    created REAL NOT NULL,
    errors BLOB,
    recipe TEXT NOT NULL DEFAULT '',
    facts TEXT NOT NULL DEFAULT '{{}}',
    UNIQUE (content_hash, degree, boundary, k)
);
CREATE TABLE IF NOT EXISTS failures (
    id INTEGER PRIMARY KEY, source TEXT NOT NULL, error TEXT NOT NULL, created REAL NOT NULL
);
{packed}
"""
#: The query snapshot (schema 5; see :mod:`.snapshot`).
PACKED_TABLE = """
CREATE TABLE IF NOT EXISTS packed (
    id INTEGER PRIMARY KEY, k INTEGER NOT NULL, n INTEGER NOT NULL, first_id INTEGER NOT NULL,
    last_id INTEGER NOT NULL, ids BLOB NOT NULL, flags BLOB NOT NULL, n_components BLOB NOT NULL,
    dims BLOB NOT NULL, measures BLOB NOT NULL, eigenvalues BLOB NOT NULL
)"""

#: SQLite's words → what they mean for a store file, and what to do.
_HINTS = (
    (
        "file is not a database",
        "is not a shapedna store (not an SQLite file: damaged, truncated or something else)",
    ),
    ("malformed", "is damaged (SQLite: database disk image is malformed); restore it from a backup"),
    (
        "readonly",
        "is read-only: it cannot be written to; copy it somewhere writable, or use a command that only reads",
    ),
    ("locked", "is locked by another process; try again when that one has finished"),
    ("unable to open", "cannot be opened (missing, or its folder is not accessible)"),
)


def store_error(path: Path, err: sqlite3.Error, doing: str) -> StoreError:
    """A one-line :class:`StoreError` naming ``path`` for the SQLite error ``err`` raised while ``doing``."""
    text = str(err)
    for words, meaning in _HINTS:
        if words in text.lower():
            return StoreError(f"store {path} {meaning}")
    return StoreError(f"store {path}: SQLite error while {doing}: {text}")


def connect(path: Path, *, readonly: bool, timeout: float) -> tuple[sqlite3.Connection, int]:
    """An open connection to the store ``path`` and its schema version (raises :class:`StoreError`).

    Read-write: created or migrated as needed, in WAL mode.  Read-only:
    ``mode=ro`` (``immutable`` where SQLite cannot otherwise read a WAL store in a
    read-only folder), nothing written.
    """
    try:
        if readonly:
            return _open_readonly(path, timeout)
        return _open_writable(path, timeout)
    except sqlite3.Error as err:
        raise store_error(path, err, "opening it") from None


def _open_readonly(path: Path, timeout: float) -> tuple[sqlite3.Connection, int]:
    uri = path.resolve().as_uri()
    for query in ("?mode=ro", "?mode=ro&immutable=1"):
        con = sqlite3.connect(uri + query, uri=True, timeout=timeout, isolation_level=None)
        try:
            version = _schema_version(con, path)
        except sqlite3.OperationalError as err:  # a WAL store without its -shm file in a read-only folder
            con.close()
            if "readonly" not in str(err) or "immutable" in query:
                raise
            continue
        except BaseException:
            con.close()
            raise
        if version is None:
            con.close()
            raise StoreError(f"store {path} is empty: it holds no shapedna store; add shapes with `shapedna db add`")
        return con, version
    raise AssertionError("unreachable")  # pragma: no cover


def _open_writable(path: Path, timeout: float) -> tuple[sqlite3.Connection, int]:
    con = sqlite3.connect(path, timeout=timeout, isolation_level=None)
    try:
        con.execute(f"PRAGMA busy_timeout={int(timeout * 1000)}")
        version = _schema_version(con, path)  # refuse foreign files before writing anything
        if version is None:  # a new store: large pages (its snapshot's blobs read 3× faster than with 4 KiB)
            con.execute(f"PRAGMA page_size={PAGE_SIZE}")
        if version != SCHEMA_VERSION:
            con.execute("PRAGMA journal_mode=WAL")
            con.execute("BEGIN IMMEDIATE")
            try:
                _create_or_migrate(con, path)
            except BaseException:
                con.execute("ROLLBACK")
                raise
            con.execute("COMMIT")
        elif con.execute("PRAGMA journal_mode").fetchone()[0] != "wal":
            con.execute("PRAGMA journal_mode=WAL")
    except BaseException:
        con.close()
        raise
    return con, SCHEMA_VERSION


def _schema_version(con: sqlite3.Connection, path: Path) -> int | None:
    """The store's schema version; ``None`` for an empty database; :class:`StoreError` for a foreign or newer one."""
    tables = {name for (name,) in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    if not tables:
        return None
    row = con.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone() if "meta" in tables else None
    if row is None or "spectra" not in tables:
        raise StoreError(
            f"store {path} is an SQLite database but not a shapedna store (no schema version or no spectra table); "
            "give --db a shapedna store or a new file name"
        )
    try:
        version = int(row[0])
    except ValueError:
        raise StoreError(
            f"store {path} has an unreadable schema version {row[0]!r}; it is not a shapedna store"
        ) from None
    if not 1 <= version <= SCHEMA_VERSION:
        raise StoreError(
            f"store {path} has store schema {version}; this shapedna reads schemas 1–{SCHEMA_VERSION}: upgrade it"
        )
    return version


def _create_or_migrate(con: sqlite3.Connection, path: Path) -> None:
    """Inside a write transaction: create the tables of an empty file, or bring an older schema up to date."""
    version = _schema_version(con, path)  # again: another process may have created or migrated it meanwhile
    if version == SCHEMA_VERSION:
        return
    if version is None:
        for statement in filter(str.strip, _SCHEMA.format(packed=PACKED_TABLE).split(";")):
            con.execute(statement)
        con.execute("INSERT INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
        return
    columns = spectra_columns(con)
    if "errors" not in columns:  # version 1
        con.execute("ALTER TABLE spectra ADD COLUMN errors BLOB")
    if "recipe" not in columns:  # versions 1–3: rows computed before recipes were recorded read ''
        con.execute("ALTER TABLE spectra ADD COLUMN recipe TEXT NOT NULL DEFAULT ''")
    if "facts" not in columns:  # versions 1–5: the facts were not recorded ('{}': told from the source)
        con.execute("ALTER TABLE spectra ADD COLUMN facts TEXT NOT NULL DEFAULT '{}'")
    con.execute(PACKED_TABLE)  # versions 1–4: an empty snapshot (all rows read one by one until a pack)
    con.execute("UPDATE meta SET value = ? WHERE key = 'schema_version'", (str(SCHEMA_VERSION),))
    logger.info("migrated store %s from schema %d to %d", path, version, SCHEMA_VERSION)


def table_names(con: sqlite3.Connection) -> set[str]:
    """Names of the store's tables."""
    return {name for (name,) in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}


def spectra_columns(con: sqlite3.Connection) -> set[str]:
    """Names of the columns of the ``spectra`` table (older read-only stores lack ``errors`` or ``recipe``)."""
    return {row[1] for row in con.execute("PRAGMA table_info(spectra)")}
