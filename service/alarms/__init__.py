"""Alarm rules on measurement points, their state changes and acknowledgement."""
