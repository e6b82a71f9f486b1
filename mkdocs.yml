site_name: radar-ekf
site_description: "Batch evaluator for radar trackers (EKF with a chi-square manoeuvre detector, IMM, UKF, CT models) against the posterior Cramer-Rao bound"
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false
theme:
  name: readthedocs
exclude_docs: |
  results/**/*.md
  results/**/*.json
  results/**/cells/
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Reproducing the paper: paper.md
  - Comparing trackers: compare.md
  - Evaluate your own tracker: own-tracker.md
  - Real aircraft as targets: recorded-flights.md
  - Tuning a tracker: tuning.md
  - A radar in clutter: clutter.md
  - Many targets: many-targets.md
  - Commands: commands.md
  - Scenario files: scenarios.md
  - Output files: outputs.md
  - Definitions: definitions.md
  - The model: model.md
  - Python API: api.md
  - Filter plugins: plugins.md
  - Guarantees and tests: guarantees.md
  - Numerical contract: numerical-contract.md
  - Performance: performance.md
  - Development: development.md
  - Architecture: architecture.md
  - API reference: reference.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            members_order: source
markdown_extensions:
  - tables
  - toc:
      permalink: true
