"""hairc: a compiler for .hair scripts that declare hairstyles (Yu 2001)."""

__version__ = "0.1.0"
