"""Runs: trials, evaluation plan / run / stats / report, recordings, demonstration collection, benches."""
