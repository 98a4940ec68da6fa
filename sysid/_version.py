"""The package version, single-sourced for ``pyproject.toml`` and saved files."""

__version__ = "0.1.0"
