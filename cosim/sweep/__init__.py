"""Parameter sweeps on dask.distributed, and runs shipped to workers without a shared disk."""
