site_name: cosim-adaptive
site_description: Neural adaptive control of multibody systems by FMI co-simulation
repo_name: cosim-adaptive
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
hooks:
  - docs/gen_reference.py
exclude_docs: |
  gen_reference.py
  reference/package_functions.md
  README-build.md
  results/step-control-table.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 3
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.snippets:
      base_path: [docs]
      check_paths: true
  - pymdownx.superfences:
      custom_fences:
        - name: mermaid
          class: mermaid
          format: !!python/name:pymdownx.superfences.fence_code_format
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorial:
      - Your own plant: tutorial-own-plant.md
  - How-to:
      - Scenario files: howto/scenarios.md
      - FMUs and FMI support: howto/fmi.md
      - Bundled plants: howto/bundled-plants.md
      - MuJoCo plants: howto/mujoco.md
      - The flexible exudyn turbine: howto/exudyn.md
      - Full-field turbulence: howto/full-field-turbulence.md
      - Units: howto/units.md
      - SSP in and out: howto/ssp.md
      - Exporting controllers as FMUs: howto/export-fmu.md
      - Sweeps on a cluster: howto/sweeps.md
      - Regression suites: howto/regression.md
      - Faults, isolation, interrupts: howto/faults.md
      - Results files: howto/results-files.md
      - Reports and progress: howto/report.md
  - Example notebooks: notebooks.md
  - Adaptation and baselines: adaptation.md
  - Paper experiments:
      - Overview: experiments/index.md
      - Double inverted pendulum: experiments/pendulum.md
      - Wind turbine: experiments/wind-turbine.md
      - Helicopter take-off: experiments/helicopter.md
  - Results:
      - Overview: results/index.md
      - Speed: results/speed.md
      - Speed, measurements and investigations: results/speed-details.md
      - Turbine NMPC on the flexible plant: results/turbine-fullfield.md
      - Turbine headline scenarios, equal information: results/turbine-headline.md
  - Concepts:
      - Architecture: architecture.md
      - Master algorithm: concepts/master-algorithm.md
      - Step-size control and extrapolation: concepts/step-control.md
  - Reference:
      - Controllers and sources: controllers.md
      - Component settings: reference/settings.md
      - Command line: reference/cli.md
      - Python API: api.md
