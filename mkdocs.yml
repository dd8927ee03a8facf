# The documentation site: `make docs` (mkdocs build --strict) writes it to build/site.
site_name: quietsky
site_description: Quiet and safe UAM traffic management with multi-agent reinforcement learning
docs_dir: docs
site_dir: build/site
strict: true
theme:
  name: mkdocs
markdown_extensions:
  - toc:
      # GitHub-style anchors (ρ kept), so the same #links work on GitHub and on the site
      slugify: !!python/name:markdown.extensions.toc.slugify_unicode
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Quickstart: install.md
  - Command line: cli.md
  - Scenario files: scenarios.md
  - Environment: env-card.md
  - Other toolchains: interop.md
  - Training: training.md
  - Results: results.md
  - Metric protocols: metrics.md
  - Energy: energy.md
  - BlueSky: bluesky.md
  - Planner: planner.md
  - Capacity balancing: dcb.md
  - Replays and maps: maps.md
  - Scaling: scaling.md
  - Benchmarks: benchmarks.md
  - Reliability: reliability.md
  - Architecture: architecture.md
  - Faithful to the reference: reference.md
