"""The package version, in one place (read by the build: pyproject's version is dynamic)."""

__version__ = "0.1.0"
