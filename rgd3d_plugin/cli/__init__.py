"""What the command-line tools (tools/*.py) share: their arguments and how they report a bad input.

In the package rather than in tools/, because the tests import these helpers and tools/ is not a package;
it is the top layer: nothing in the package imports it.
"""
