"""The server: bus, console, eval, recordings, datasets, bench and the `houston` command line."""
