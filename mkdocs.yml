# The documentation site: .venv/bin/mkdocs serve (live) or make docs (built into site/, warnings as errors)
site_name: neurosmc
site_description: Neural-network-assisted sliding mode control of robot manipulators, in PyTorch
docs_dir: docs
site_dir: site
strict: true
not_in_nav: |
  findings/*/*.md
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
nav:
  - Home: index.md
  - User guide:
      - The paper reproduction: guide/reproduction.md
      - A single configuration: guide/single-run.md
      - From Python: guide/python.md
      - Running experiments: guide/experiments.md
      - Running on a cluster: guide/cluster.md
      - Config groups: guide/config-groups.md
      - TensorBoard: guide/tensorboard.md
      - When things go wrong: guide/troubleshooting.md
      - Writing a component: guide/components.md
      - Reading the paper: reading-the-paper.md
  - Findings:
      - findings/index.md
      - Tables 1-2, paired: findings/paired.md
      - The stability map: findings/stability_map.md
      - Readings of the paper: findings/readings.md
      - Architectures: findings/architectures.md
      - Baselines: findings/baselines.md
      - Chattering: findings/chattering.md
      - The learning rule: findings/learning_rule.md
      - Tuning: findings/tuning.md
      - Sample time: findings/sample_time.md
      - The real arm: findings/real_arm.md
      - Steady state and long runs: findings/long_run.md
  - Performance: performance.md
  - API reference:
      - reference/index.md
      - Robot and dynamics: reference/robot.md
      - Trajectories: reference/trajectories.md
      - Controllers: reference/control.md
      - Networks: reference/networks.md
      - Learning rules: reference/learning.md
      - Simulation: reference/simulation.md
      - Metrics: reference/metrics.md
      - Runs, grids and experiments: reference/experiment.md
      - Logging and plots: reference/output.md
      - Kernel generation: reference/codegen.md
  - Layout and tests: development.md
markdown_extensions:
  - tables
  - admonition
  - attr_list
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details
  - pymdownx.snippets:
      base_path: [docs]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_options:        # "dtype, device: ..." documents two parameters in one entry; types are
              warn_unknown_params: false   # in the signatures
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            separate_signature: true
