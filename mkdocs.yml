# The reference pages under docs/ (the README is the front page). `mkdocs build --strict` in
# .ci/run; `pip install -e ".[docs]"` installs MkDocs.
site_name: skelcli
site_description: Command-line glTF 2.0 skeleton inspector
docs_dir: docs
strict: true
theme:
  name: mkdocs
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - The model: model.md
  - Commands:
      - tree: commands/tree.md
      - fk: commands/fk.md
      - check: commands/check.md
      - rules: commands/rules.md
      - fix: commands/fix.md
      - diff: commands/diff.md
      - humanoid: commands/humanoid.md
      - render: commands/render.md
      - info: commands/info.md
      - pose: commands/pose.md
      - retarget: commands/retarget.md
      - export: commands/export.md
      - motion: commands/motion.md
  - Rules: rules.md
  - Configuration: configuration.md
  - Formats: formats.md
  - Errors and safety: errors.md
  - Python API: api.md
  - Architecture: architecture.md
  - Development: development.md
  - Recipes: recipes.md
