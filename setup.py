"""Builds `rgd3d_plugin._C`: every op under csrc/ops, CPU always, CUDA when available or FORCE_CUDA=1.

`RGD3D_WITH_OPS=0` (as mmcv's MMCV_WITH_OPS=0) builds the package without the op library: the set-up scripts
install editable that way, then build the library in place once with `python setup.py build_ext --inplace`,
whose ninja state in build/ makes the next build incremental (an editable install compiles in a throw-away
folder, which would compile everything twice).

The sources under csrc/ops/cpu/capability/ are compiled once per CPU capability, as ATen builds its CPU kernels:
baseline flags, and on x86-64 again with -mavx2 -mfma, each into its own namespace (RGD3D_CPU_CAPABILITY); the
library picks one at run time (csrc/ops/cpu/core/cpu_capability.h). This works with GCC and clang alike.
"""
import glob
import os
import platform
import shutil

from setuptools import setup
from setuptools.command.build_py import build_py

# name -> extra compiler flags. Both with -fno-trapping-math: the vectorised alpha loops need it (same values).
_CPU_CAPABILITIES = {"default": ["-fno-trapping-math"]}
if platform.machine().lower() in ("x86_64", "amd64"):
    _CPU_CAPABILITIES["avx2"] = ["-fno-trapping-math", "-mavx2", "-mfma"]
_CAPABILITY_DIR = os.path.join("csrc", "ops", "cpu", "capability")


def _extensions():
    import torch
    from torch.utils.cpp_extension import CUDA_HOME, CppExtension, CUDAExtension

    root = os.path.dirname(os.path.abspath(__file__))
    cpu_sources = sorted(glob.glob(os.path.join("csrc", "ops", "*.cpp"))
                         + glob.glob(os.path.join("csrc", "ops", "cpu", "*.cpp"))
                         + glob.glob(os.path.join("csrc", "ops", "cpu", "core", "*.cpp")))
    cuda_sources = sorted(glob.glob(os.path.join("csrc", "ops", "cuda", "*.cu"))
                          + glob.glob(os.path.join("csrc", "ops", "cuda", "*.cpp")))
    want_cuda = os.environ.get("FORCE_CUDA", "0") == "1" or (torch.cuda.is_available() and CUDA_HOME is not None)
    if want_cuda and torch.version.cuda is None:
        raise RuntimeError("FORCE_CUDA=1 but the installed torch is a CPU build; install a CUDA build of torch first.")
    extra = {"cxx": ["-O3", "-fopenmp"]}
    # As ATen's own kernels: each file includes the operator headers it uses (ATen/ops/*.h), which compiles in a
    # fraction of <ATen/ATen.h>'s time; an <ATen/ATen.h> include is then a compile error.
    define_macros = [("TORCH_ASSERT_ONLY_METHOD_OPERATORS", None)]
    if "avx2" in _CPU_CAPABILITIES:
        define_macros.append(("RGD3D_HAVE_CPU_AVX2", None))
    sources = cpu_sources
    ext_cls = CppExtension
    if want_cuda:
        sources = cpu_sources + cuda_sources
        ext_cls = CUDAExtension
        define_macros.append(("WITH_CUDA", None))
        extra["nvcc"] = ["-O3"]
    print(f"[rgd3d_plugin] building _C with CUDA={want_cuda}, torch {torch.__version__}, "
          f"TORCH_CUDA_ARCH_LIST={os.environ.get('TORCH_CUDA_ARCH_LIST', '<auto>')}, {len(sources)} sources, "
          f"CPU capabilities {', '.join(f'{k} {v}' for k, v in _CPU_CAPABILITIES.items())} for "
          f"{_CAPABILITY_DIR}/*.cpp")
    return [ext_cls(
        name="rgd3d_plugin._C",
        sources=sources,
        include_dirs=[os.path.join(root, "csrc")],
        define_macros=define_macros,
        extra_compile_args=extra,
        extra_link_args=["-fopenmp"],
        py_limited_api=False,
    )]


def _cmdclass():
    from torch.utils.cpp_extension import BuildExtension

    class BuildWithCpuCapabilities(BuildExtension.with_options(no_python_abi_suffix=True, use_ninja=True)):
        """Compiles csrc/ops/cpu/capability/*.cpp once per CPU capability, then builds the extension as usual."""

        def build_extension(self, ext):
            sources = sorted(glob.glob(os.path.join(_CAPABILITY_DIR, "*.cpp")))
            objects = []
            for name, flags in _CPU_CAPABILITIES.items():
                args = dict(ext.extra_compile_args)
                args["cxx"] = list(args["cxx"]) + flags
                objects += self.compiler.compile(
                    sources, output_dir=os.path.join(self.build_temp, f"cpu_{name}"),
                    macros=ext.define_macros + [("RGD3D_CPU_CAPABILITY", f"cpu_{name}")],
                    include_dirs=ext.include_dirs, debug=self.debug, extra_postargs=args, depends=ext.depends)
            # Linked after the extension's own objects, baseline before AVX2: where the variants share an inline
            # library function (a std:: template), the linker keeps the first copy, the baseline one.
            ext.extra_objects = [o for o in ext.extra_objects or [] if o not in objects] + objects  # idempotent
            super().build_extension(ext)

    return {"build_ext": BuildWithCpuCapabilities}


# ---- Interpreter start-up hook: rgd3d_plugin_startup.pth (beside this file) at site-packages' top level imports
# rgd3d_plugin_startup.py at every start-up, so that mmengine reads `rgd3d_plugin::` bases in a process that
# imported nothing of ours (rgd3d_plugin/integration/startup_hook.py says what it does and how it stays cheap).
# A wheel gets it from build_py below; an editable wheel from the build backend (build_backend/). A .pth runs in
# name order: this one sorts after setuptools' `__editable__.*.pth`, whose finder serves the module in an
# editable install.
STARTUP_PTH = "rgd3d_plugin_startup.pth"


# ---- Packaged configs: configs/ ships as rgd3d_plugin/.mim/configs, where mmengine resolves a config base
# written `rgd3d_plugin::rgd3d/rgd3d_vod.py` (the layout mmdet3d uses for `mmdet3d::`; how mmengine finds the
# folder: rgd3d_plugin/integration/config_table.py). mmengine also reads `.mim/model-index.yml` first; an empty index
# sends every lookup to `.mim/configs/<path>`.
class BuildPyWithConfigs(build_py):
    """build_py that also copies the repository's configs/ into the built package and the start-up .pth beside it
    (not in editable mode: there the package is the repository's folder, whose .mim/configs is a link to configs/
    and .mim/model-index.yml the same empty index; the build backend adds the .pth to an editable wheel)."""

    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return
        root = os.path.dirname(os.path.abspath(__file__))
        mim = os.path.join(self.build_lib, "rgd3d_plugin", ".mim")
        shutil.rmtree(mim, ignore_errors=True)
        configs = os.path.join(root, "configs")
        shutil.copytree(configs, os.path.join(mim, "configs"), ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        with open(os.path.join(mim, "model-index.yml"), "w", encoding="utf-8") as f:
            f.write("Import: []\n")
        shutil.copyfile(os.path.join(root, STARTUP_PTH), os.path.join(self.build_lib, STARTUP_PTH))

    def get_outputs(self, include_bytecode=True):
        outputs = super().get_outputs(include_bytecode)
        if getattr(self, "editable_mode", False):
            return outputs
        return outputs + [os.path.join(self.build_lib, STARTUP_PTH)]


# RGD3D_WITH_OPS=0: the package without its op library (the module docstring says when).
_WITH_OPS = os.environ.get("RGD3D_WITH_OPS", "1") != "0"
setup(ext_modules=_extensions() if _WITH_OPS else [], cmdclass={**_cmdclass(), "build_py": BuildPyWithConfigs})
