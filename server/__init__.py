"""The bus, the console, the trial runner and the `houston` command line."""
