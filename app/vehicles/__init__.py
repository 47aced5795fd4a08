"""vehicles feature."""
