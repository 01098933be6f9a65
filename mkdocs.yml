site_name: swarm-landing
site_description: A ten-drone leader-follower swarm soft-landing on a moving deck - the paper's LQR-I, a PettingZoo env, residual RL agents.
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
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
            heading_level: 2
            members_order: source
nav:
  - Home: index.md
  - Get started: getting-started.md
  - User guide:
      - Reproducing the paper: guide/reproduce.md
      - The PettingZoo environment: guide/env.md
      - A realistic sea and sky: guide/realism.md
      - Evaluating policies: guide/evaluation.md
      - Training residual agents: guide/training.md
      - Other RL stacks: guide/rl-stacks.md
      - Scaling out (Ray): guide/scale-out.md
      - ONNX export: guide/export.md
      - Videos: guide/videos.md
      - SuperSuit: supersuit.md
  - Models: models.md
  - Extending: extending.md
  - Results: results.md
  - Speed: speed.md
  - Architecture: architecture.md
  - API reference: reference.md
  - Changelog: changelog.md
