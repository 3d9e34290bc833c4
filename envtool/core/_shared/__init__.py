"""Helpers shared by every domain of the core."""
