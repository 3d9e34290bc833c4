"""Thin click CLI: parse, read, call the core, write, report."""
