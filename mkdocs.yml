# The documentation site: `mkdocs serve` to read it locally, `mkdocs build --strict` in CI
# (the `docs` extra installs mkdocs-material and mkdocstrings). The front page is README.md
# itself (docs/hooks/front_page.py puts it there, its links made relative to docs/).
site_name: redundancy
site_description: Dynamic redundancy resolution of robot manipulators
docs_dir: docs
exclude_docs: |
  hooks/
hooks:
  - docs/hooks/front_page.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

plugins:
  - search
  - autorefs
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            # the docstrings name several parameters in one entry ("dt, hold: ...") and give
            # array arguments no type: neither is a broken reference
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            heading_level: 3

# A broken link, a missing anchor or an unresolved reference is a warning, and
# `--strict` turns every warning into a failed build.
validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn

nav:
  - Home: index.md
  - Getting started: getting_started.md
  - User guide:
      - The command line: cli.md
      - Simulation settings: settings.md
      - Your own robot: own_robot.md
      - Robot files and meshes: robot_files.md
      - Joint limits: limits.md
      - Your own law: own_law.md
      - Paths: paths.md
      - Studies and sweeps: studies.md
      - The whole-path optimum: optimum.md
      - The receding horizon: receding_horizon.md
      - The benchmark: bench.md
      - The viewer: viewer.md
      - Video: video.md
      - Safety: safety.md
  - Background:
      - The math: math.md
      - example-robot-data's arms: corpus.md
      - Benchmarks: benchmarks.md
      - Benchmark results: bench_results.md
  - Development:
      - Testing: testing.md
      - API reference: api.md
