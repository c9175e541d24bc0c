# mmengine reads this index before `.mim/configs/<path>`; with no metafiles every `rgd3d_plugin::` base is
# looked up as a file under .mim/configs (rgd3d_plugin/config_provider.py).
Import: []
