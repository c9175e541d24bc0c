# Local hooks: `pip install pre-commit && pre-commit install`, then they run on every `git commit`
# (`pre-commit run --all-files` for the whole tree). Ruff reads its rules from pyproject.toml; here it may fix
# what it safely can. CI only checks (`ruff check .`), it never rewrites.
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.5  # keep equal to the ruff that CI installs
    hooks:
      - id: ruff-check  # `ruff check`; no `ruff-format` hook: the style is kept by hand (see pyproject.toml)
        args: [--fix]
  - repo: https://github.com/pre-commit/pre-commit-hooks
    rev: v6.0.0
    hooks:
      - id: trailing-whitespace
      - id: end-of-file-fixer
      - id: check-yaml
      - id: check-added-large-files
