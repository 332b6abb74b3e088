# pre-commit hooks: the static checks of `make lint`, run with the tools in .venv (make setup).
# Local hooks only, so pre-commit fetches nothing. Once per clone: .venv/bin/pre-commit install
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format
        entry: .venv/bin/ruff format --force-exclude
        language: system
        types_or: [python, pyi]
      - id: mypy
        name: mypy
        entry: .venv/bin/mypy  # the whole package, as mypy.ini says
        language: system
        pass_filenames: false
        files: ^(hump_predictor/.*\.pyi?|mypy\.ini)$
      - id: lint-imports
        name: lint-imports (import contracts)
        entry: .venv/bin/lint-imports --no-logo
        language: system
        pass_filenames: false
        files: ^(hump_predictor/.*\.py|\.importlinter)$
