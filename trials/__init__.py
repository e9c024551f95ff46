"""Walking trials: the `walker` command line, reproductions, recording and reports."""
