"""A fixture that collects this plugin's notes (`rgd3d_plugin: ...`) about scope substitutions, as logged through
mmengine's current logger, with no note logged earlier in the process counting as given."""
import logging

import pytest
from mmengine.logging import MMLogger

from rgd3d_plugin.integration import scopes


class _NoteCatcher(logging.Handler):
    def __init__(self):
        super().__init__(level=logging.DEBUG)
        self.messages = []

    def emit(self, record):
        if record.getMessage().startswith("rgd3d_plugin: "):
            self.messages.append(record.getMessage())


@pytest.fixture
def notes(monkeypatch):
    """The list of the notes logged during the test, substitution switched on."""
    monkeypatch.setattr(scopes, "_noted", set())
    monkeypatch.delenv(scopes.SWITCH, raising=False)
    logger = MMLogger.get_current_instance()
    catcher, level = _NoteCatcher(), logger.level
    logger.addHandler(catcher)
    logger.setLevel(logging.INFO)
    yield catcher.messages
    logger.removeHandler(catcher)
    logger.setLevel(level)
