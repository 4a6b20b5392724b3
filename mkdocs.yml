# The documentation site: mkdocs with the material theme, the API reference from the docstrings
# (mkdocstrings). `mkdocs build --strict` turns every warning into an error, a link to a page or
# an anchor that does not exist included (tests/test_docs.py runs it). A new page: add the file
# under docs/ and one line to nav.
site_name: ppfc-mj
site_description: A MuJoCo testbed for safe formation flight of quadrotors under prescribed-performance control
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features: [navigation.sections, content.code.copy]
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
  not_found: warn
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
      # GitHub's anchors ("Overriding keys: `--set`" -> #overriding-keys---set), so that one
      # link works on GitHub and on the site
      slugify: !!python/object/apply:pymdownx.slugs.slugify {kwds: {case: lower}}
  - pymdownx.superfences
  - pymdownx.highlight
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            show_source: false
            show_root_heading: true
            members_order: source
            docstring_style: google
            show_if_no_docstring: false
            filters: ["!^_"]
nav:
  - Home: index.md
  - Getting started:
      - Running scenarios: run.md
      - Scenario reference: scenarios.md
      - Your own controller: tutorial-controller.md
      - Command line: cli.md
  - Results:
      - Findings: findings.md
      - The paper's claims: claims.md
      - Speed and scale: speed.md
  - Guides:
      - Baselines: baselines.md
      - Comparing controllers: compare.md
      - Safety filter: safety_filter.md
      - Sweeps: sweeps.md
      - Tuning: tune.md
      - The formation-safety benchmark: benchmark.md
      - State estimation: estimation.md
      - Reliability: reliability.md
      - Environments: env.md
      - Safety gate: gate.md
      - Recording: recording.md
      - Watching and video: video.md
      - Platforms: platforms.md
  - Reference:
      - Python API: api.md
      - API reference: reference.md
      - Architecture: architecture.md
