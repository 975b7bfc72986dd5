site_name: tendoscope
site_description: Real-time shape and velocity estimation of tendon-driven soft manipulators from actuator readings
repo_url: ""
docs_dir: docs
site_dir: site
strict: true
theme:
  name: mkdocs
hooks:
  - tools/docs_readme_hook.py
nav:
  - Home: index.md
  - Comparison with the paper: paper-comparison.md
  - Estimators and unknown loads: estimators.md
  - Design-study sweeps: sweeps.md
  - Independent plant (PyElastica): plant.md
  - Strain bases: bases.md
  - Constitutive law: constitutive-law.md
  - Hysteretic disk friction: friction.md
  - A real robot (CRL dataset): real-robot.md
  - Sensor fusion (base wrench, IMU): fusion.md
  - Design notes:
      - GVS implementation notes: design/gvs-implementation-notes.md
      - Package layout: design/layout.md
  - API reference:
      - Public API: api/index.md
      - Model: api/model.md
      - Set-ups: api/setups.md
      - Simulation: api/simulation.md
      - Estimation: api/estimation.md
      - Experiment: api/experiment.md
      - Live and view: api/live.md
      - Studies: api/studies.md
      - Sweeps: api/sweep.md
      - Plant: api/plant.md
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - fenced_code
