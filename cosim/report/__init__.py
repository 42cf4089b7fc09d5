"""Results directories read back (cosim.load) and shown (the HTML report)."""
