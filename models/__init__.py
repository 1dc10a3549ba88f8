"""The MJCF models, installed with the package as ``exo.models`` (see models/README.md)."""
