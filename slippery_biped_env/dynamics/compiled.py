"""CasADi functions made cheap to call from numpy, for the simulator's inner loop.

An ordinary CasADi call from Python costs 5-40 us of conversion overhead whatever it computes;
the dynamics of a 7-dof biped cost about a microsecond. Two things close that gap:

1. Evaluation through ``Function.buffer()``: inputs and outputs are numpy arrays bound once to the
   function's memory, so a call is a single C function call (under a microsecond of overhead).
2. Code generation: the function is emitted as C by CasADi, compiled once with the system's C
   compiler and loaded with ``casadi.external``. The shared library is cached on disk under a hash
   of its source, so later runs load it instantly. Without a compiler the function runs in CasADi's
   virtual machine instead, which is slower but gives the same numbers.

Set ``SLIPPERY_BIPED_COMPILE=0`` to force the virtual machine, and ``SLIPPERY_BIPED_CACHE`` to move
the cache (default ``$XDG_CACHE_HOME/slippery_biped_env`` or ``~/.cache/slippery_biped_env``).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path
from types import SimpleNamespace

import casadi as ca
import numpy as np

__all__ = ["CompiledFunction", "cache_directory", "compile_library", "compile_to_c"]

_COMPILE_FLAGS = ("-O2", "-shared", "-fPIC", "-fno-math-errno")


def cache_directory() -> Path:
    """Where compiled shared libraries are kept between runs."""
    if "SLIPPERY_BIPED_CACHE" in os.environ:
        return Path(os.environ["SLIPPERY_BIPED_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "slippery_biped_env"


def _compiler() -> str | None:
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return name
    return None


def compile_to_c(function: ca.Function) -> ca.Function:
    """The same function, generated as C, compiled (or taken from the cache) and loaded."""
    return compile_library([function], function.name())[0]


def compile_library(functions: list[ca.Function], library_name: str) -> list[ca.Function]:
    """Generate several functions into one C file, compile it once (or reuse the cache), load.

    Falls back to the functions themselves, with a warning, when no C compiler is available or
    ``SLIPPERY_BIPED_COMPILE=0`` is set.
    """
    if os.environ.get("SLIPPERY_BIPED_COMPILE", "1") == "0":
        return functions
    compiler = _compiler()
    if compiler is None:
        warnings.warn(
            "no C compiler found: CasADi functions run in its virtual machine (slower)",
            RuntimeWarning,
            stacklevel=2,
        )
        return functions
    with tempfile.TemporaryDirectory() as scratch:
        source_path = Path(scratch) / f"{library_name}.c"
        generator = ca.CodeGenerator(source_path.name, {"with_header": False})
        for function in functions:
            generator.add(function)
        generator.generate(scratch + os.sep)
        source = source_path.read_bytes()
        key = hashlib.sha256(source + " ".join(_COMPILE_FLAGS).encode()).hexdigest()[:20]
        library = cache_directory() / f"{library_name}_{key}.so"
        if not library.exists():
            library.parent.mkdir(parents=True, exist_ok=True)
            partial = library.with_suffix(f".{os.getpid()}.tmp")
            command = [compiler, *_COMPILE_FLAGS, str(source_path), "-o", str(partial), "-lm"]
            result = subprocess.run(command, capture_output=True, text=True, check=False)
            if result.returncode != 0:
                warnings.warn(
                    f"compiling {library_name} failed, using CasADi's VM: {result.stderr[:400]}",
                    RuntimeWarning,
                    stacklevel=2,
                )
                return functions
            partial.replace(library)  # atomic: a concurrent run never loads half a library
    return [ca.external(function.name(), str(library)) for function in functions]


def _with_dense_outputs(function: ca.Function) -> ca.Function:
    """Buffers hold only structural nonzeros, so make every output dense (inputs must be)."""
    for i in range(function.n_in()):
        if not function.sparsity_in(i).is_dense():
            raise ValueError(f"{function.name()}: input {function.name_in(i)!r} must be dense")
    if all(function.sparsity_out(i).is_dense() for i in range(function.n_out())):
        return function
    symbols = function.sx_in() if function.is_a("SXFunction") else function.mx_in()
    outputs = [ca.densify(out) for out in function.call(symbols)]
    names = (function.name_in(), function.name_out())
    return ca.Function(function.name(), symbols, outputs, *names)  # type: ignore[arg-type]


def _raw(array: np.ndarray) -> memoryview:
    """The array's memory as a flat buffer (CasADi's layout is column-major)."""
    return memoryview(array.reshape(-1, order="A"))  # type: ignore[arg-type]


class CompiledFunction:
    """A CasADi function bound to numpy buffers: ``f(*inputs)`` returns copies of the outputs.

    ``inputs[i]`` and ``outputs[i]`` are the bound arrays themselves (column-major, shaped like the
    CasADi arguments, column vectors flattened to 1-D); ``arg.<name>`` and ``res.<name>`` are the
    same arrays under the function's argument and result names, so callers never depend on their
    order. A hot loop may write into ``inputs``, call :meth:`evaluate` and read ``outputs`` without
    any allocation.
    """

    def __init__(self, function: ca.Function, *, compile: bool = True):
        function = _with_dense_outputs(function)
        self._bind(function, compile_to_c(function) if compile else function)

    @classmethod
    def bundle(
        cls, functions: list[ca.Function], library_name: str, *, compile: bool = True
    ) -> list[CompiledFunction]:
        """Several functions compiled into one shared library (one compiler run)."""
        dense = [_with_dense_outputs(function) for function in functions]
        loaded = compile_library(dense, library_name) if compile else dense
        out = []
        for function, implementation in zip(dense, loaded, strict=True):
            instance = cls.__new__(cls)
            instance._bind(function, implementation)
            out.append(instance)
        return out

    def _bind(self, function: ca.Function, implementation: ca.Function) -> None:
        self.function = implementation
        self.name = function.name()
        self.inputs = [self._buffer(function.size_in(i)) for i in range(function.n_in())]
        self.outputs = [self._buffer(function.size_out(i)) for i in range(function.n_out())]
        self.arg = SimpleNamespace(**dict(zip(function.name_in(), self.inputs, strict=True)))
        self.res = SimpleNamespace(**dict(zip(function.name_out(), self.outputs, strict=True)))
        self._buffers, self._evaluate = self.function.buffer()
        for i, array in enumerate(self.inputs):
            self._buffers.set_arg(i, _raw(array))  # type: ignore[call-arg]
        for i, array in enumerate(self.outputs):
            self._buffers.set_res(i, _raw(array))  # type: ignore[call-arg]

    @staticmethod
    def _buffer(shape: tuple[int, int]) -> np.ndarray:
        rows, cols = shape
        if cols == 1:
            return np.zeros(rows)
        return np.zeros((rows, cols), order="F")

    def evaluate(self) -> None:
        """Evaluate on the current contents of ``inputs``, writing into ``outputs``."""
        self._evaluate()

    def __call__(self, *args: np.ndarray | float) -> tuple[np.ndarray, ...]:
        if len(args) != len(self.inputs):
            raise TypeError(f"{self.name} takes {len(self.inputs)} inputs, got {len(args)}")
        for target, value in zip(self.inputs, args, strict=True):
            value = np.asarray(value, dtype=float)
            if value.size != target.size:
                raise ValueError(
                    f"{self.name}: an input of shape {value.shape} does not fit {target.shape}"
                )
            target[...] = value.reshape(target.shape, order="F")
        self._evaluate()
        return tuple(array.copy() for array in self.outputs)
