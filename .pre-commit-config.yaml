# pre-commit hooks: the same checks as .ci/run, before each commit (see CONTRIBUTING.md).
#   .venv/bin/pip install pre-commit && .venv/bin/pre-commit install
# Every hook is local and runs the tool the test extra put in .venv (language: system), so the
# versions and the config (pyproject.toml) are CI's and pre-commit downloads nothing.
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
      - id: pyright
        name: pyright
        # the whole project (include = ["src"] in pyproject.toml): a change can break a caller elsewhere
        entry: env PYRIGHT_PYTHON_IGNORE_WARNINGS=1 .venv/bin/pyright --pythonpath .venv/bin/python
        language: system
        types: [python]
        pass_filenames: false
      - id: lint-imports
        name: import contracts (lint-imports)
        entry: .venv/bin/lint-imports
        language: system
        types: [python]
        pass_filenames: false
