"""predictions feature."""
