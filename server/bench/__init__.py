"""Benchmarks (`houston bench ...`) and the fault suite: figures against targets, each met or missed."""
