"""Backend choice shared by the compiled ops: which backends exist, which one a call runs on, and how to build one.

Importing the package never needs the compiled library `rgd3d_plugin._C`. One rule for every op
(`select_backend`): `backend='auto'` runs the compiled backend of the inputs' device when the loaded library has
it, else the op's pure-PyTorch reference (the same results, slower), with one warning per op and device that says
what is missing and how to build it; a compiled backend asked for by name that is not built raises that message
as a RuntimeError. While `torch.compile` traces a call, the ops skip every
check that reads a Python scalar or build information (`tracing()`): the eager call that any compiled model is
first built and run with has already made them, and under `torch.compile(dynamic=True)` the scalars are symbolic.
"""
import functools
import importlib
import warnings
from typing import Optional, Tuple

import torch

BACKENDS = ("auto", "cpu", "cuda", "torch")

_BUILD_HINT = ("Build it from the repository root with `pip install -e . --no-build-isolation` "
               "(add FORCE_CUDA=1 and TORCH_CUDA_ARCH_LIST for the CUDA backend, with a CUDA build of torch), "
               "or use backend='torch'.")


@functools.lru_cache(maxsize=None)
def load_library() -> Tuple[bool, str]:
    """Imports `rgd3d_plugin._C` once (its ops register themselves). Returns (loaded, error message)."""
    try:
        importlib.import_module("rgd3d_plugin._C")
    except ImportError as err:  # a missing or stale build must not break `import rgd3d_plugin`
        return False, str(err)
    return True, ""


def build_info() -> dict:
    """Which backends of the compiled ops exist, what they were built against, and which CPU code runs.

    Returns:
        dict with `compiled`, `cpu` and `cuda` (bool), `built_with_torch`, `cuda_version` (str or None),
        `runtime_torch`, `cpu_capabilities` (the CPU instruction-set variants compiled, e.g. ['default', 'avx2'])
        and `cpu_capability` (the one the CPU kernels use now: the best one the CPU supports, capped by the
        environment variable RGD3D_CPU_CAPABILITY when it is set), or `error` when the library could not be loaded.

    Raises:
        ValueError: RGD3D_CPU_CAPABILITY holds an unknown value.
    """
    info = {"compiled": False, "cpu": False, "cuda": False, "built_with_torch": None, "cuda_version": None,
            "runtime_torch": torch.__version__, "cpu_capabilities": [], "cpu_capability": None}
    loaded, error = load_library()
    if not loaded:
        info["error"] = error
        return info
    fields = _compiled_fields()
    info.update(compiled=True, cpu=fields.get("cpu") == "1", cuda=fields.get("cuda") == "1",
                built_with_torch=fields.get("torch"), cuda_version=fields.get("cuda_version"),
                cpu_capabilities=fields.get("cpu_capabilities", "").split(","),
                cpu_capability=torch.ops.rgd3d_plugin._cpu_capability())
    return info


@functools.lru_cache(maxsize=None)
def _compiled_fields() -> dict:
    """What the loaded library was compiled with (fixed for the process): the `key=value;...` of `_build_info`."""
    return dict(item.split("=", 1) for item in torch.ops.rgd3d_plugin._build_info().split(";"))


@functools.lru_cache(maxsize=None)
def _missing_backend(device_type: str, op_name: str, library_op: Optional[str] = None) -> Optional[str]:
    """Why `op_name` has no compiled backend for `device_type`, or None when it has one (cached per call).
    `library_op`: the op's name in the library, checked to exist (a build older than the op lacks it)."""
    loaded, error = load_library()
    if not loaded:
        return f"{op_name}: the compiled library rgd3d_plugin._C is not available ({error}). {_BUILD_HINT}"
    if library_op is not None and not has_op(library_op):
        return (f"{op_name}: rgd3d_plugin._C has no such op (it was built from older sources): rebuild it. "
                f"{_BUILD_HINT}")
    if device_type not in ("cpu", "cuda"):
        return f"{op_name}: no compiled backend for device type '{device_type}'; use backend='torch'."
    if _compiled_fields().get(device_type) != "1":
        return f"{op_name}: rgd3d_plugin._C was built without {device_type.upper()}. {_BUILD_HINT}"
    return None


@functools.lru_cache(maxsize=None)
def has_op(op_name: str) -> bool:
    """Whether the loaded library defines `rgd3d_plugin::<op_name>` (a stale build may lack a newer op)."""
    return load_library()[0] and hasattr(torch.ops.rgd3d_plugin, op_name)


def has_backend(device_type: str, op_name: str, library_op: Optional[str] = None) -> bool:
    """Whether `op_name` has a compiled backend for `device_type` in the loaded library."""
    return _missing_backend(device_type, op_name, library_op) is None


def require_backend(device_type: str, op_name: str, library_op: Optional[str] = None) -> None:
    """Raises a RuntimeError naming the op, the backend and how to build it, if that backend is not compiled."""
    problem = _missing_backend(device_type, op_name, library_op)
    if problem is not None:
        raise RuntimeError(problem)


def tracing() -> bool:
    """True while torch.compile traces the call: the ops then skip their scalar, value and build checks."""
    return torch.compiler.is_compiling()


@functools.lru_cache(maxsize=None)
def _warn_reference_fallback(op_name: str, device_type: str, library_op: Optional[str]) -> None:
    """Warns once per op and device that 'auto' runs the reference, and why."""
    reason = _missing_backend(device_type, op_name, library_op) or f"{op_name}: no compiled {device_type} backend."
    warnings.warn(f"{reason} backend='auto' runs the pure-PyTorch reference instead (the same results, slower).",
                  RuntimeWarning, stacklevel=4)


def select_backend(op_name: str, backend: str, device: torch.device, *, library_op: Optional[str] = None,
                   needs_grad: bool = False, deterministic_cuda_backward: bool = True) -> str:
    """The backend a call runs on, by the one rule of every op: 'cpu', 'cuda' (compiled) or 'torch' (reference).

    'auto' takes the compiled backend of `device` when the loaded library has it, else 'torch' after a warning
    (once per op and device) that names what is missing and how to build it. A compiled backend asked for by
    name must be built. While torch.compile traces, nothing is checked (the eager call already chose).

    Args:
        op_name: named in the errors and the warning.
        backend: 'auto', 'cpu', 'cuda' or 'torch'.
        device: where the inputs are.
        library_op: the op's name in the library, checked to exist (a build older than the op lacks it).
        needs_grad: whether this call will be differentiated.
        deterministic_cuda_backward: False when the op's CUDA backward is not deterministic; 'auto' then takes
            'torch' on CUDA while `torch.use_deterministic_algorithms(True)` is on and gradients are needed.

    Raises:
        ValueError: an unknown backend, or a compiled backend for another device than the inputs'.
        RuntimeError: a compiled backend asked for by name that is not built (the message says how to build it).
    """
    chosen = _requested_backend(op_name, backend, device, needs_grad=needs_grad,
                                deterministic_cuda_backward=deterministic_cuda_backward)
    if chosen == "torch" or tracing():
        return chosen
    if backend != "auto":
        require_backend(chosen, op_name, library_op)
        return chosen
    if has_backend(chosen, op_name, library_op):
        return chosen
    _warn_reference_fallback(op_name, chosen, library_op)
    return "torch"


def _requested_backend(op_name: str, backend: str, device: torch.device, *, needs_grad: bool,
                       deterministic_cuda_backward: bool) -> str:
    """The backend a call asks for (arguments as for `select_backend`), before it is checked to be built."""
    if backend not in BACKENDS:
        raise ValueError(f"{op_name}: backend must be one of {BACKENDS}, got {backend!r}")
    device_type = device.type
    if backend == "auto":
        if (device_type == "cuda" and needs_grad and not deterministic_cuda_backward
                and torch.are_deterministic_algorithms_enabled()):
            return "torch"
        return device_type
    if backend != "torch" and backend != device_type:
        raise ValueError(f"{op_name}: backend '{backend}' needs inputs on {backend}, got {device_type}")
    return backend
