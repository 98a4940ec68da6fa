site_name: shaketable-sysid
site_description: System identification of earthquake-simulation shaking tables — ARX, IV, OE, ARMAX, BJ, N4SID, RLS, Kalman tracking and LSTM on one estimator contract.
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  hooks/
hooks:
  - docs/hooks/tutorials.py
  - docs/hooks/math.py

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
  palette:
    primary: indigo

nav:
  - Home: index.md
  - "Tutorial: CAR identification of the dual table": tutorial/car_identification.md
  - Choosing a model structure: tutorial/model_structures.md
  - From identification to drive signals: tutorial/drive_signals.md
  - "From a white-noise table test to the specimen's modes": tutorial/modal_analysis.md
  - How the toolkit is built: architecture.md
  - Writing your own estimator: plugins.md
  - Studies and reports: studies.md
  - API reference:
      - Data and files: api/data.md
      - The estimator contract: api/contract.md
      - Estimators: api/estimators.md
      - Plants: api/plants.md
      - Waves: api/waves.md
      - Metrics: api/metrics.md
      - Frequency response: api/frequency.md
      - Drive-signal iteration: api/replication.md
      - Plots: api/plot.md
      - Studies and reports: api/study.md

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            members_order: source
            show_root_heading: true
            heading_level: 2
            merge_init_into_class: true
            show_signature_annotations: false
            separate_signature: true

markdown_extensions:
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: [.]
      check_paths: true
  - pymdownx.highlight
  - tables

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
