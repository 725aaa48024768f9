site_name: cellular-ants-env
site_description: Cellular robotic ants, a PettingZoo multi-agent environment of robot teams crossing an unknown area in formation with pheromone trails.
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
  palette:
    primary: green
  font: false  # no fonts fetched from a font service: the site works offline
extra_css:
  - stylesheets/extra.css
hooks:
  - docs/hooks.py
exclude_docs: |
  generate.py
  hooks.py
  tutorials/*.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            show_source: false
            docstring_style: google
            show_root_heading: true
            members_order: source
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
validation:
  links:
    not_found: warn
    anchors: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorials:
      - A CA episode: tutorials/ca_episode.md
      - Watch an episode (replay): tutorials/replay.md
      - Rank a policy: tutorials/rank_checkpoint.md
      - Train a tiny PPO and rank it: tutorials/tiny_ppo.md
      - Roll out in TorchRL: tutorials/torchrl_loop.md
  - The environment:
      - Scenarios: scenarios.md
      - The environment: environment.md
      - Physics (e-puck bodies): physics.md
      - Watching a run: watching.md
  - Env cards:
      - paper_rect: cards/paper_rect.md
      - paper_ellipse: cards/paper_ellipse.md
      - paper_dynamic: cards/paper_dynamic.md
      - webots_rect: cards/webots_rect.md
      - webots_circle: cards/webots_circle.md
      - webots_dynamic: cards/webots_dynamic.md
      - rects: cards/rects.md
      - ellipses: cards/ellipses.md
      - mixed: cards/mixed.md
      - moving: cards/moving.md
      - traps: cards/traps.md
      - corridors: cards/corridors.md
      - mazes: cards/mazes.md
      - dense: cards/dense.md
      - large: cards/large.md
      - teams: cards/teams.md
      - rooms: cards/rooms.md
      - caves: cards/caves.md
      - combs: cards/combs.md
      - bottlenecks: cards/bottlenecks.md
      - boxed_starts: cards/boxed_starts.md
      - bays: cards/bays.md
      - pillars: cards/pillars.md
      - warehouse: cards/warehouse.md
      - crossings: cards/crossings.md
      - labyrinths: cards/labyrinths.md
      - diagonals: cards/diagonals.md
  - Policies:
      - The CA rules: ca-rules.md
      - Planners, the yardstick: planners.md
      - Learned baselines: learned-baselines.md
      - Where we differ from the paper: paper.md
  - Evaluation and leaderboard: evaluation.md
  - Use with your library: libraries.md
  - Command line: cli.md
  - Running on a cluster: cluster.md
  - Security and durability: security.md
  - Speed: speed.md
  - Architecture and development: architecture.md
  - API reference: api.md
  - Changelog: changelog.md
