"""Defaults that the CLI needs at start-up, in a module with no dependencies.

``esail --help`` builds every command's help text; importing :mod:`esail.methods` for these
names would pull in NumPy and the method modules first (about 0.1 s). :mod:`esail.methods`
re-exports them, so ``esail.methods.DEFAULT_METHOD`` stays the name to use in code.
"""

METHOD_NAMES = ("direct", "bezier", "hybrid")
"""The solution methods by name: the keys of :data:`esail.methods.METHODS`."""

DEFAULT_METHOD = "hybrid"
"""What ``esail.solve`` and ``esail transfer`` use when no method is named."""
