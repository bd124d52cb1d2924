# No loop detection.
