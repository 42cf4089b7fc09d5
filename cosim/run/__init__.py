"""One scenario run end to end (run_scenario) and its results directory: outdir, metrics, plots."""
