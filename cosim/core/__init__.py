"""The vocabulary of every layer: errors (at the bottom), settings, units, Component and System,
the registries, caches and scratch folders, progress and interrupts."""
