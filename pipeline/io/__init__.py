"""I/O shell: scenario, sweep and dataset files, logs.

``reader`` reads typed TOML tables strictly and finds files by name; ``names`` holds the one
name rule of scenario, sweep and dataset files; ``scenario`` (with ``scenario_world``,
``scenario_motion``, ``scenario_settings``) parses scenario files; ``sweep_file`` (with
``sweep_points``) parses sweep files; ``mcap_log`` and ``mcap_json`` write MCAP logs.
"""
