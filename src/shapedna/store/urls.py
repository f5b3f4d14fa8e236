"""Store locations that are URLs: which ones, and how to show them without their password.

No database module is imported here (the command line's argument checks use it).
"""

from __future__ import annotations

from urllib.parse import urlsplit, urlunsplit

__all__ = ["is_postgres_url", "redact"]


def is_postgres_url(location: str | object) -> bool:
    """Whether ``location`` names a PostgreSQL store (``postgresql://…`` or ``postgres://…``)."""
    return isinstance(location, str) and location.split("://", 1)[0].lower() in ("postgresql", "postgres")


def redact(url: str) -> str:
    """``url`` with its password, if any, replaced by ``***`` (for messages, logs and output)."""
    try:
        parts = urlsplit(url)
        if parts.password is None:
            return url
        user = parts.username or ""
        host = parts.hostname or ""
        if ":" in host:
            host = f"[{host}]"
        netloc = f"{user}:***@{host}" + (f":{parts.port}" if parts.port else "")
        return urlunsplit((parts.scheme, netloc, parts.path, parts.query, parts.fragment))
    except ValueError:  # not parseable as a URL: show nothing of what follows the scheme's user part
        return url.split("://", 1)[0] + "://***"
