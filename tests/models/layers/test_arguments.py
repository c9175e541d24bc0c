"""require_default: a value equal to the only accepted one passes (lists and tuples alike, recursively); any other
is refused naming the component, the argument, the value and the accepted one."""
import pytest

from rgd3d_plugin.models.layers import require_default


@pytest.mark.parametrize("value, default", [
    (None, None), ([1, 2], (1, 2)), (dict(a=[1, (2, 3)]), dict(a=(1, [2, 3]))), (False, False), (1.0, 1)])
def test_an_equal_value_passes(value, default):
    require_default("SECOND", "arg", value, default)


@pytest.mark.parametrize("value, default", [
    (True, 1), (0, False), ([1, 2], (1, 2, 3)), (dict(a=1), dict(a=1, b=2)), ("x", None), ([1], 1)],
    ids=["True-1", "0-False", "shorter", "fewer-keys", "str-None", "list-scalar"])
def test_another_value_is_refused(value, default):
    with pytest.raises(ValueError, match=r"^SECOND: arg=.* is not supported, only "):
        require_default("SECOND", "arg", value, default)


def test_the_message_names_everything_and_appends_the_hint():
    with pytest.raises(ValueError) as err:
        require_default("SECOND", "pretrained", "second.pth", None, why="load weights with load_from")
    assert str(err.value) == "SECOND: pretrained='second.pth' is not supported, only None; load weights with load_from"
    with pytest.raises(ValueError) as err:
        require_default("SECONDFPN", "upsample_cfg", (1, 2), [1])
    assert str(err.value) == "SECONDFPN: upsample_cfg=(1, 2) is not supported, only [1]"
