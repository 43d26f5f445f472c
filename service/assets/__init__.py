"""Assets (machines) and their measurement points (a sensor on a bearing housing)."""
