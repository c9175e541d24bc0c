"""The `notes` fixture (tests/integration/log_notes.py) for the scope tests."""
from tests.integration.log_notes import notes  # noqa: F401 (a fixture)
