"""Scenario files: the TOML a user writes, read and checked into a dict, and built into a System
(build_system)."""
