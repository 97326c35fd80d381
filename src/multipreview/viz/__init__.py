"""Seeing it: matplotlib figures of maps and runs."""
