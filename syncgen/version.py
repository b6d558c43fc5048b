"""syncgen's version: a leaf module that every stage may import (the one source of the version;
pyproject.toml reads it too)."""

__version__ = "0.1.0"
