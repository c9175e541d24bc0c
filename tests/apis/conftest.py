"""Fixtures of the inference API tests: a small seeded detector and a log-record catcher."""
import logging

import pytest
import torch
from mmengine.logging import MMLogger

from tests.apis.helpers import DEMO_CONFIG


@pytest.fixture(scope="module")
def demo_model():
    """configs/demo/rgd3d_demo.py with seeded random weights (its predictions are many low-score boxes)."""
    from rgd3d_plugin.apis import init_detector

    torch.manual_seed(0)
    return init_detector(str(DEMO_CONFIG))


class _Catcher(logging.Handler):
    def __init__(self):
        super().__init__(level=logging.DEBUG)
        self.messages = []

    def emit(self, record):
        self.messages.append(record.getMessage())


@pytest.fixture
def log_messages(demo_model):
    """The messages that reach mmengine's current logger during the test (at INFO and above); after
    `demo_model`, which makes the tools' logger the current one."""
    logger = MMLogger.get_current_instance()
    catcher, level = _Catcher(), logger.level
    logger.addHandler(catcher)
    logger.setLevel(logging.INFO)
    yield catcher.messages
    logger.removeHandler(catcher)
    logger.setLevel(level)
