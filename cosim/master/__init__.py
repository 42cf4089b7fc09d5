"""The co-simulation master: the time loop (Execution), algorithms, step control, initialization,
observers, and components run out of process."""
