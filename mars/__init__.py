"""The ``mars`` command: the composition root that builds settings, links, service and app.

Nothing imports this package; it imports everything.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
