"""The package version, in a module of its own: modules that print or store it import it from
here, not from the package root, whose lazy re-export of :mod:`esail.api` would make every
one of them part of an import cycle (esail -> esail.api -> ... -> esail). Keep it equal to
``version`` in pyproject.toml."""

__version__ = "0.1.0"
