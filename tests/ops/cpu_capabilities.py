"""The CPU code paths of the compiled splat that this machine can run, for tests that run on each of them."""
import pathlib
import platform

from rgd3d_plugin.ops import build_info


def cpu_flags() -> set:
    """The instruction-set flags of this CPU from /proc/cpuinfo (empty where there is none)."""
    path = pathlib.Path("/proc/cpuinfo")
    if not path.is_file():
        return set()
    for line in path.read_text().splitlines():
        if line.startswith("flags"):
            return set(line.split(":", 1)[1].split())
    return set()


def runnable_capabilities() -> list:
    """'default', plus 'avx2' where it is compiled and the CPU has AVX2 and FMA."""
    compiled = build_info()["cpu_capabilities"]
    has_avx2 = platform.machine().lower() in ("x86_64", "amd64") and {"avx2", "fma"} <= cpu_flags()
    return ["default"] + (["avx2"] if "avx2" in compiled and has_avx2 else [])
