site_name: activeseat
site_description: >-
  Workbench for active seat vibration control: biodynamic model fitting, seat path
  identification, adaptive controller design, benchmark and export.
docs_dir: docs
exclude_docs: |
  _ext/
strict: true

theme:
  name: material
  font: false            # no web fonts: the site reads the same offline
  features:
    - navigation.sections
    - toc.integrate          # the page's contents in the left bar: room for wide tables
    - navigation.top
    - navigation.footer
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: indigo
      accent: indigo

extra_css:
  - stylesheets/extra.css

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The main job: main-job.md
  - User guide:
      - Fitting body models: fitting.md
      - Identifying the paths: identification.md
      - Controllers: controllers.md
      - The benchmark: benchmark.md
      - Comfort and road input: comfort.md
      - Robustness to model error: robustness.md
      - Export and runtime: export-runtime.md
      - Sweeps and Pareto fronts: sweeps.md
      - The rig twins and validation: rig-twins.md
  - Reference:
      - Command line: cli.md
      - File formats: file-formats.md
      - Shipped data (datacard): datasets.md
      - Thesis reproduction: thesis.md
  - Notebooks:
      - Model fits (GOF): notebooks/gof_comparison.ipynb
      - Identification to exported controller: notebooks/controller_benchmark.ipynb
      - Bounce and pitch: notebooks/bounce_pitch.ipynb
  - Contributing:
      - Extending: extending.md
      - Development: development.md
  - API reference:
      - seatbase: api/seatbase.md
      - fitting: api/fitting.md
      - sysid: api/sysid.md
      - design: api/design.md
      - design.controllers: api/design-controllers.md
      - design.plants: api/design-plants.md
      - design.benchmark: api/design-benchmark.md
      - design.sweep: api/design-sweep.md
      - design.robustness: api/design-robustness.md
      - activeseat: api/activeseat.md

plugins:
  - search
  - mkdocs-jupyter:
      # shown as written: the tests execute them, and executing them here would take the build
      # well past two minutes (controller_benchmark alone is about 100 s of CPU)
      execute: false
      include_source: true
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            # reads the project's one-line "name : description" items and Sphinx roles
            extensions:
              - docs/_ext/docstring_style.py:ProjectDocstrings
            docstring_style: numpy
            show_submodules: true
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 1
            members_order: source
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
