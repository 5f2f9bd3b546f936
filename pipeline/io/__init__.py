"""I/O shell: scenario, sweep, design and dataset files, recorded runs, logs.

``reader`` reads typed TOML tables strictly and finds files by name; ``names`` holds the one
name rule of scenario, sweep and dataset files; ``scenario`` (with ``scenario_world``,
``scenario_motion``, ``scenario_settings``) parses scenario files; ``sweep_file`` (with
``sweep_points``) parses sweep files; ``design_file`` parses design files; ``dataset_file``
parses dataset files (into :mod:`pipeline.replay.dataset_spec` and
:mod:`pipeline.replay.estimator_spec`); ``robot_logs`` (the Thymio text files) and ``ros2_bag``
(ROS 2 bags in MCAP) read recorded runs, ``map_image`` the floor map; ``mcap_log`` and
``mcap_json`` write MCAP logs, ``replay_mcap`` a replay's.
"""
