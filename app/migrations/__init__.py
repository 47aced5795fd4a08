"""Alembic migrations of the service schema (run by app.db.migrate)."""
