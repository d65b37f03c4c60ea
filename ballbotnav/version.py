"""The package's version, apart from the package root (which loads the public API): any layer
may import it."""

__version__ = "0.1.0"
