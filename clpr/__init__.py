"""clpr: continual LiDAR place recognition."""

__version__ = "0.1.0"
