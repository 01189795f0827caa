"""planopt tests, one folder per package (search, assign, report, learned); the CLI, the
scenario schema and the public API at the top."""
