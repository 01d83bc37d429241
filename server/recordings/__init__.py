"""What a run leaves behind (MCAP recordings, the results store), read by the console and eval."""
