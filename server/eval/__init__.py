"""The evaluation (`houston eval`): the paper's protocol, trials, failure modes and the report."""
