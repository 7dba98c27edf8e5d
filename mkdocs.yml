# qlearn's documentation site: `make docs` builds it into site/ (strict: a warning
# fails the build), `make docs-serve` serves it on localhost. The network may be
# closed: the theme loads no fonts or scripts from elsewhere (font: false).
site_name: qlearn
site_description: Q-learning at native speed, checked against the exact optimum
docs_dir: docs
site_dir: site
strict: true
# A link to a missing page or a missing heading on a page is a warning, so an error.
validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
# The command line's reference is written from click's own help at build time.
hooks:
  - docs/hooks/cli_reference.py
  - docs/hooks/apps_reference.py
exclude_docs: |
  hooks/
theme:
  name: material
  font: false
  features:
    - navigation.sections
    - navigation.top
    - search.highlight
    - content.code.copy
extra_css:
  - stylesheets/extra.css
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
            # The hooks a learner family overrides are on reference/extending.md, not
            # among the verbs a user calls.
            filters:
              - "!^_[^_]"
              - "!^(setup_live|setup_tables|step_learner|learn_model|reserve_model|load_more|arrays_to_save|meta_to_save|from_file|provenance)$"
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorials:
      - "1. The factory robot": tutorials/factory-robot.md
      - "2. Taxi: random against trained": tutorials/taxi.md
      - "3. The partly random robot": tutorials/slip-grid.md
      - "4. Your own problem": tutorials/your-problem.md
      - "5. Tic-tac-toe and self-play": tutorials/tictactoe.md
      - "6. Three applications": tutorials/applications.md
      - "7. From the table to a network": tutorials/dqn.md
      - "8. Sweeps, locally and on Ray": tutorials/sweeps.md
      - "9. Dyna: a learned model": tutorials/dyna.md
      - "10. Traces and tile coding": tutorials/mountain-car.md
  - How-to:
      - Choose hyperparameters: how-to/hyperparameters.md
      - Read a learning curve: how-to/learning-curve.md
      - Save and load: how-to/save-and-load.md
      - Reproduce a run: how-to/reproduce.md
      - Run on many cores: how-to/many-cores.md
      - Run a sweep on Ray: how-to/ray.md
      - Serve the page: how-to/serve.md
  - Reference:
      - The API at a glance: reference/overview.md
      - The qlearn package: reference/api.md
      - Extending qlearn (the hooks): reference/extending.md
      - The applications: reference/apps.md
      - The command line: reference/cli.md
      - JSON output: reference/json.md
      - File formats: reference/file-formats.md
  - Explanation:
      - Architecture: explanation/architecture.md
      - The seminar's examples: explanation/seminar.md
      - The book's learners: explanation/book.md
      - The kernels: explanation/kernels.md
      - How the DQN is trained: explanation/dqn.md
      - The applications in detail: explanation/applications.md
      - Sweeps in detail: explanation/sweeps.md
      - The web page in detail: explanation/web.md
      - The benchmarks: explanation/benchmarks.md
  - Gallery: gallery.md
  - Develop qlearn: development.md
