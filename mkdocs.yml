site_name: holoforce
site_description: >-
  Robust adaptive motion/force tracking control of robot manipulators on uncertain holonomic
  constraints (Chiu, Lian & Wu, Automatica 2004), for any URDF robot.
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  hooks.py
  griffe_roles.py

hooks:
  - docs/hooks.py

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
  links:
    not_found: warn
    anchors: warn

theme:
  name: mkdocs
  highlightjs: false            # the theme would fetch highlight.js from a CDN: the site stays offline

markdown_extensions:
  - toc:
      permalink: true
  - attr_list
  - tables
  - admonition
  - md_in_html
  - pymdownx.superfences
  # TeX between $…$ and $$…$$ (or \begin{gather}…), typeset by MathJax served from the site
  - pymdownx.arithmatex:
      generic: true

extra_css:
  - css/math.css

extra_javascript:
  - js/mathjax-config.js
  - js/mathjax/tex-svg.js

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            # the docstrings' reST roles (:class:`Robot`) become cross-references
            extensions:
              - docs/griffe_roles.py:RolesToReferences
            docstring_style: google
            docstring_options:
              # the docstrings document grouped arguments ("q, dq: ...") and leave many
              # types to the signature; griffe's checks for both are off, the rest stay errors
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 2
            merge_init_into_class: true
            show_if_no_docstring: false
            filters: ["!^_"]

nav:
  - Home: index.md
  - Guides:
      - Your own URDF with a built-in constraint: guides/urdf.md
      - Your own φ (an expression, or Python): guides/own-constraint.md
      - Sweeps, locally and on Dask: guides/sweeps.md
      - Tune gains for your robot: guides/tune.md
      - Real contact, the MuJoCo engine: guides/mujoco.md
      - The law on a real robot: guides/real-robot.md
      - Reading a report: guides/report.md
      - The compiled core and the Python path: guides/backends.md
  - Theory:
      - The paper's law: theory.md
      - The paper's Section 4 example: example.md
      - Reconstruction choices: reconstruction.md
      - Force extensions beyond the paper: force-extensions.md
  - Design records (RFCs): rfc/index.md
  - API reference:
      - Overview: api/index.md
      - The public API (hf.*): api/public.md
      - holoforce: api/holoforce.md
      - robot: api/robot.md
      - constraints: api/constraints.md
      - reference: api/reference.md
      - models: api/models.md
      - control: api/control.md
      - scenario: api/scenario.md
      - simulation: api/simulation.md
      - outputs: api/outputs.md
      - sweep: api/sweep.md
      - tuning: api/tuning.md
      - cli: api/cli.md
  - Changelog: changelog.md
