site_name: elmap_cvx
site_description: Robot learning from demonstration with elastic maps (Hertel et al., IROS 2022)
repo_name: elmap_cvx
docs_dir: docs
site_dir: build/site
strict: true
# docs/hooks.py renders the docstrings' Sphinx roles (:func:`x`) as code; it is not a page
hooks:
  - docs/hooks.py
exclude_docs: |
  hooks.py

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts: concepts.md
  - Constraints and solvers: constraints.md
  - Robot execution: robot.md
  - Task files: tasks.md
  - Reproducing the paper: reproducing.md
  - API reference:
      - api/index.md
      - Top level: api/elmap_cvx.md
      - Method (core): api/core.md
      - Constraints: api/constraints.md
      - Solvers: api/solvers.md
      - Metrics: api/metrics.md
      - Datasets: api/datasets.md
      - Baselines: api/baselines.md
      - Robot: api/robot.md
      - Task files: api/tasks.md
      - Paper experiments: api/paper.md
      - Numerics: api/numerics.md
      - Plotting and the CLI: api/plotting.md

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.arithmatex:
      generic: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            show_if_no_docstring: false
            merge_init_into_class: true
