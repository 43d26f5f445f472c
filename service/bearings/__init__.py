"""Bearings: the built-in catalogue (read-only) and each organization's own geometries."""
