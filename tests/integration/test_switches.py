"""The one rule of the RGD3D_NO_* switches: 1 turns a change off, unset / empty / 0 leaves it on, anything else is
an error naming the variable."""
import pytest

from rgd3d_plugin.integration.switches import switched_off

VARIABLE = "RGD3D_NO_SOMETHING"


@pytest.mark.parametrize("value, off", [(None, False), ("", False), ("0", False), (" 0 ", False), ("1", True)])
def test_values(monkeypatch, value, off):
    if value is None:
        monkeypatch.delenv(VARIABLE, raising=False)
    else:
        monkeypatch.setenv(VARIABLE, value)
    assert switched_off(VARIABLE) is off


@pytest.mark.parametrize("value", ["yes", "true", "2", "off"])
def test_any_other_value_is_an_error_naming_the_variable(monkeypatch, value):
    monkeypatch.setenv(VARIABLE, value)
    with pytest.raises(ValueError, match=rf"^{VARIABLE}='{value}': expected 1 \(off\) or 0 \(on\)$"):
        switched_off(VARIABLE)
