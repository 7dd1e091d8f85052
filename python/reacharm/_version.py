"""The package version: a leaf module any layer may import (the package's own __init__ imports the API)."""

__version__ = "0.1.0"
