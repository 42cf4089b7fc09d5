"""Controllers and signal sources of a scenario exported as FMI 2.0 CS FMUs."""
