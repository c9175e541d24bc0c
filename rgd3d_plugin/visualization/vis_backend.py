"""TensorBoard logging that is optional: without the tensorboard package it warns once and does nothing."""
import logging

from mmengine.logging import print_log
from mmengine.visualization import TensorboardVisBackend

from rgd3d_plugin.registry import VISBACKENDS


class _NoWriter:
    """Accepts the SummaryWriter calls TensorboardVisBackend makes and drops them."""

    def add_text(self, *args, **kwargs) -> None:
        pass

    def add_image(self, *args, **kwargs) -> None:
        pass

    def add_scalar(self, *args, **kwargs) -> None:
        pass

    def close(self) -> None:
        pass


@VISBACKENDS.register_module()
class OptionalTensorboardVisBackend(TensorboardVisBackend):
    """mmengine's TensorboardVisBackend, except that a missing tensorboard package is not an error.

    mmengine raises ImportError at the first logged scalar, killing the training run; logging to the text
    log and `LocalVisBackend` goes on either way.
    """

    def _init_env(self) -> None:
        try:
            super()._init_env()
        except ImportError:
            print_log("tensorboard is not installed, so TensorBoard logging is off "
                      "(`pip install tensorboard` turns it on)", logger="current", level=logging.WARNING)
            self._tensorboard = _NoWriter()
