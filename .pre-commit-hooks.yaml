# pre-commit hooks for asset repositories:
#   repos:
#     - repo: https://github.com/skelcli/skelcli
#       rev: v0.1.0
#       hooks:
#         - id: skelcli-check
- id: skelcli-check
  name: skelcli check (glTF skeleton lint)
  description: Lint glTF 2.0 skeletons, frames, skins and animations with skelcli check.
  entry: skelcli check
  language: python
  files: (?i)\.(gltf|glb)$
  types: [file]
  require_serial: false
