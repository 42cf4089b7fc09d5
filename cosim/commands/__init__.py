"""The cosim command line: verbs, cosim list / describe."""
