"""The version, in one place: the package metadata and the file format read it here."""

__version__ = "0.1.0"
