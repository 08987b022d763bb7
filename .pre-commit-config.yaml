# pre-commit install: ruff's lint (with fixes) and formatter on every commit, as `make lint` checks them.
# Uses the ruff of the environment (.[test] extras), so that hooks and CI run the same version offline.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check --fix
        language: system
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format
        entry: ruff format
        language: system
        types_or: [python, pyi]
