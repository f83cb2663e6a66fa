"""Paths and guidance: analytic and waypoint paths, their arc-length tables, and the guidance laws
that turn a path and a measured state into heading and speed references (docs/model.md §2)."""
