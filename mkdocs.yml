site_name: sebic
site_description: Event-based impulsive control of a planar one-legged hopping robot
docs_dir: docs
site_dir: site
strict: true
# The griffe extension below is build code, not a page.
exclude_docs: |
  *.py

theme:
  name: material
  # No web fonts: the build and the site fetch nothing from the internet.
  font: false
  features:
    - navigation.sections
    - content.code.copy

nav:
  - Home: index.md
  - Design: design.md
  - Robustness protocol: robustness.md
  - Basins of attraction: basins.md
  - One policy for many speeds: speed.md
  - Shipped results: results.md
  - Command line: cli.md
  - API reference:
      - sebic.model: api/model.md
      - sebic.optim: api/optim.md
      - sebic.profiles: api/profiles.md
      - sebic.control: api/control.md
      - sebic.rl: api/rl.md
      - sebic.analysis.robustness: api/robustness.md
      - sebic.analysis.basins: api/basins.md
      - sebic.parallel: api/parallel.md
      - sebic.report: api/report.md

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences

plugins:
  # Only the offline plugins: no "social" (downloads fonts) and no "privacy" (downloads assets).
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            extensions:
              - docs/griffe_roles.py:SphinxRolesToCode
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_submodules: false
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            heading_level: 2
