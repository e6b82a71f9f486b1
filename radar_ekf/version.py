"""The package version, in a leaf that imports nothing, so any module may read it without
running the package's face (``radar_ekf/__init__``)."""

__version__ = "0.3.0"
