site_name: elgen
site_description: Event-triggered leader-follower consensus of networked Euler-Lagrange agents, as engineering software
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

exclude_docs: |
  hooks/

hooks:
  - docs/hooks/elgen_docs.py

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            heading_level: 3
            members_order: source
            show_signature_annotations: true
            separate_signature: false
            filters: ["!^_"]

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Tutorial, your robot end to end: tutorial.md
  - Guide:
      - Every command in one tour: guide.md
      - Spec files: specs.md
      - Agents from URDF: urdf.md
      - Proven model bounds: proofs.md
      - Gain design: gain-design.md
      - Simulation and generated code: simulation.md
      - Verification: verification.md
      - Trigger laboratory: triggers.md
      - Mixed fleets: fleets.md
      - Sweeps and Monte Carlo: sweep.md
      - Tuning: tune.md
      - FMUs: fmu.md
      - Co-simulation: cosimulation.md
      - Paper report: paper-report.md
      - Paper notes: paper-notes.md
      - Packaging: packaging.md
  - Reference:
      - Python API: reference/python.md
      - Command line: reference/cli.md
      - C API: reference/c-api.md
  - Architecture: architecture.md
  - Changelog: changelog.md
