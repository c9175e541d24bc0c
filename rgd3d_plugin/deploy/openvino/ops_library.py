"""Where the OpenVINO extension library of the compiled ops is: `librgd3d_openvino_ops.so`, built by
`bash tools/build_openvino_ops.sh` from csrc/openvino/ (docs/ops.md, "OpenVINO ops"). Standard library only."""
import os

LIBRARY_NAME = "librgd3d_openvino_ops.so"
# The type names of the library's ops (csrc/openvino/*_op.h), as they appear in a converted model.
SPLAT_OP = "BevGaussianSplat"
EXTENSION_OPS = (SPLAT_OP, "RadiusNeighbors", "CircleNms")
BUILD_COMMAND = "bash tools/build_openvino_ops.sh"


def ops_library_path() -> str:
    """The path of the built library, for `openvino.convert_model(..., extension=[path])` and
    `openvino.Core().add_extension(path)`.

    Raises:
        FileNotFoundError: when the library is not built, naming the missing file and the build command.
    """
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), LIBRARY_NAME)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"the OpenVINO ops library {path} is not built; build it with: {BUILD_COMMAND} "
                                "(in the repository, with the `openvino` package installed)")
    return path
