"""Figures (matplotlib, imported lazily with the Agg backend)."""
