# The documentation site: `make docs` builds it into build/site/ (mkdocs, Material theme).
# The configuration lives in docs/config/ (the project's top level holds no other files);
# paths are relative to this directory.
site_name: beamtrack
site_description: >-
  Reproduce, check and extend "Trajectory Tracking among Landmarks and Binary Sensor-Beams"
  (Tovar & Murphey)
docs_dir: ..
site_dir: ../../build/site
exclude_docs: |
  config/
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - navigation.top
    - content.code.copy
    - search.suggest

hooks:
  - mkdocs_hooks.py

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.arithmatex:
      generic: true

extra_javascript:
  - https://unpkg.com/mathjax@3/es5/tex-mml-chtml.js

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [../..]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            heading_level: 2

nav:
  - Home: index.md
  - User guide:
      - guide/index.md
      - The stages: guide/stages.md
      - Scenario files: guide/scenarios.md
      - Sweeps: guide/sweeps.md
      - The e-puck experiments: guide/epuck.md
      - Real robot data: guide/replay.md
      - Scoring a replay: guide/replay-scoring.md
      - Dataset files: guide/datasets.md
      - Artifacts: guide/artifacts.md
      - The reference check: guide/reference-check.md
      - Filtering from beam crossings: guide/filtering.md
      - Switching-time optimization: guide/switching.md
      - User-written switching modes: guide/user-modes.md
      - Lower bounds on a schedule: guide/bounds.md
      - Where to put the markings: guide/design.md
      - Performance: guide/performance.md
  - Tutorials:
      - A new scenario from scratch: tutorials/new-scenario.md
      - Your own robot's ROS 2 bag: tutorials/ros2-bag.md
  - Method: method/index.md
  - Results:
      - results/index.md
      - Filtering: results/filtering.md
      - Switching: results/switching.md
      - The e-puck experiments: results/epuck.md
      - Sweeps: results/sweeps.md
      - Tuned baseline and ablation: results/baseline.md
      - Real robot data: results/real-robot-data.md
  - Where we differ from the paper: differences.md
  - API reference:
      - api/index.md
      - Geometry: api/geometry.md
      - Estimation: api/estimation.md
      - Control: api/control.md
      - Switching: api/switching.md
      - Trajectories and robots: api/models.md
      - Simulation and sweeps: api/sim.md
      - Claims and plots: api/claims.md
      - Scenario model and input files: api/io.md
      - Replay: api/replay.md
      - Stages and artifacts: api/stages.md
  - Development: development.md
