"""The ``hump-predictor`` command-line tool: main, and one module per command group."""
