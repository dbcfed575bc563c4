"""anavi: robot noise awareness from visuals of indoor environments."""

__version__ = "0.1.0"
