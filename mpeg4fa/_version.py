"""The package version (one place: the package, its exporters and its caches read it)."""

__version__ = "0.1.0"
