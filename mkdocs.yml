# qlearn's documentation site: `make docs` builds it into site/ (strict: a warning
# fails the build), `make docs-serve` serves it on localhost. The network may be
# closed: the theme loads no fonts or scripts from elsewhere (font: false).
site_name: qlearn
site_description: Q-learning at native speed, checked against the exact optimum
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  font: false
  features:
    - navigation.sections
    - navigation.top
    - search.highlight
    - content.code.copy
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            merge_init_into_class: true
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorials:
      - The factory robot: tutorials/factory-robot.md
      - "Taxi: random against trained": tutorials/taxi.md
  - How-to:
      - Run a sweep on Ray: ray.md
  - Reference:
      - The qlearn package: reference/api.md
  - Gallery: gallery.md
