# plaid's documentation site: `make docs` builds it into site/ (git-ignored), offline, every
# warning an error. The configuration reference is generated from the config dataclasses at
# build time (docs_hooks.py); the API reference from the docstrings (mkdocstrings).
site_name: plaid
site_description: Progressive learning and integration of locomotion skills via distillation (PLAiD), on MuJoCo, on a laptop CPU.
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  font: false             # no web fonts: the site reads offline
  features: [navigation.sections, navigation.top, content.code.copy, search.highlight]
plugins:
  - search
  - offline               # the site works from files (file://), without a server
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
hooks:
  - docs_hooks.py
markdown_extensions:
  - attr_list
  - admonition
  - tables
  - toc: {permalink: true}
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets: {base_path: ["."], check_paths: true}
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - "Tutorial: your own skill": tutorial-own-skill.md
  - Concepts: MODEL.md
  - Configuration reference: configuration.md
  - Limits: LIMITS.md
  - API reference: api.md
  - Results: RESULTS.md
  - Benchmarks: BENCHMARKS.md
  - Decisions: DECISIONS.md
  - Running on a cluster: CLUSTER.md
  - Changelog: changelog.md
