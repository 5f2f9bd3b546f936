"""I/O shell: scenario files, tables, logs."""
