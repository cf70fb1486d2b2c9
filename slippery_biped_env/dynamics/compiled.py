"""CasADi functions made cheap to call from numpy, for the simulator's inner loop.

An ordinary CasADi call from Python costs 5-40 us of conversion overhead whatever it computes;
the dynamics of a 7-dof biped cost about a microsecond. Two things close that gap:

1. Evaluation through ``Function.buffer()``: inputs and outputs are numpy arrays bound once to the
   function's memory, so a call is a single C function call (under a microsecond of overhead).
2. Code generation: the function is emitted as C by CasADi, compiled once with the system's C
   compiler and loaded with ``casadi.external``. The shared library is cached on disk under a hash
   of its source, so later runs load it instantly. Without a compiler the function runs in CasADi's
   virtual machine instead, which is slower but gives the same numbers.

The cache is not trusted blindly: loading a damaged shared library can kill the interpreter
(a truncated file is a SIGBUS, with no traceback). Each library is written with a sidecar,
``NAME.so.json``, that records its size and SHA-256; a library whose sidecar is missing or does
not match is rebuilt. Files are written with :func:`slippery_biped_env.atomic.write_bytes` (a
temporary name unique to the call, flushed to disk, then renamed into place), so concurrent builds
never see half a file. A cache directory that cannot be written is replaced, with one warning, by
a private directory under the system's temporary directory, and if that fails too the functions
run in the virtual machine.

Set ``SLIPPERY_BIPED_COMPILE=0`` to force the virtual machine, and ``SLIPPERY_BIPED_CACHE`` to move
the cache (default ``$XDG_CACHE_HOME/slippery_biped_env`` or ``~/.cache/slippery_biped_env``).
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import platform
import shutil
import stat
import subprocess
import tempfile
import threading
import warnings
from collections.abc import Sequence
from pathlib import Path
from types import SimpleNamespace

import casadi as ca
import numpy as np

from slippery_biped_env.atomic import write_bytes

__all__ = [
    "CompiledFunction",
    "cache_directory",
    "compile_library",
    "compile_source",
    "compile_to_c",
    "fallback_cache_directory",
    "generate_c",
    "with_dense_outputs",
]

#: No contraction of a*b+c into a fused multiply-add (GCC's default on targets that have one):
#: compiled rules that the Python loop also evaluates (:mod:`..hybrid.arithmetic`) must round
#: as Python does. Without ``-ffast-math`` neither ``-O3`` nor the host's instruction set
#: changes a result: every operation is still one correctly rounded IEEE operation, in the
#: source's order (the sample chains run about a fifth faster than at ``-O2`` on x86-64).
_COMPILE_FLAGS = ("-O3", "-shared", "-fPIC", "-fno-math-errno", "-ffp-contract=off")
#: Tried first, for the host's instruction set; a compiler that rejects it builds without it.
#: A library built so runs only on a processor like this one, so the cache key names the
#: processor (:func:`_processor`): a cache shared by different machines keeps one per kind.
_HOST_FLAGS = ("-march=native",)
_warned: set[str] = set()  # problems already reported in this process
_warned_lock = threading.Lock()


def cache_directory() -> Path:
    """Where compiled shared libraries are kept between runs."""
    if "SLIPPERY_BIPED_CACHE" in os.environ:
        return Path(os.environ["SLIPPERY_BIPED_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "slippery_biped_env"


def fallback_cache_directory() -> Path:
    """The cache used when :func:`cache_directory` cannot be written: private to this user."""
    user = os.getuid() if hasattr(os, "getuid") else os.getlogin()
    return Path(tempfile.gettempdir()) / f"slippery_biped_env-{user}"


def _compiler() -> str | None:
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return name
    return None


def _warn_once(key: str, message: str) -> None:
    with _warned_lock:
        if key in _warned:
            return
        _warned.add(key)
    warnings.warn(message, RuntimeWarning, stacklevel=3)


def _sidecar(library: Path) -> Path:
    return library.with_name(library.name + ".json")


def _problem(library: Path) -> str | None:
    """Why ``library`` must not be loaded (None: it is the file its sidecar recorded)."""
    try:
        record = json.loads(_sidecar(library).read_text())
        size, digest = int(record["size"]), str(record["sha256"])
    except FileNotFoundError:
        return "no sidecar"
    except (OSError, ValueError, TypeError, KeyError) as error:
        return f"unreadable sidecar ({error})"
    try:
        if library.stat().st_size != size:
            return f"size {library.stat().st_size} bytes, recorded {size}"
        if hashlib.sha256(library.read_bytes()).hexdigest() != digest:
            return "checksum differs from the recorded one"
    except OSError as error:
        return f"unreadable ({error})"
    return None


def _store(directory: Path, name: str, data: bytes, *, private: bool) -> Path:
    """Write a library and its sidecar into ``directory`` (OSError if it cannot be written)."""
    directory.mkdir(parents=True, exist_ok=True, mode=0o700 if private else 0o777)
    if private:  # a shared temporary directory: only a directory of our own is safe to load from
        info = directory.stat()
        if (hasattr(os, "getuid") and info.st_uid != os.getuid()) or info.st_mode & (
            stat.S_IWGRP | stat.S_IWOTH
        ):
            raise PermissionError(f"{directory} is not private to this user")
    library = directory / name
    record = {"size": len(data), "sha256": hashlib.sha256(data).hexdigest()}
    write_bytes(library, data, mode=0o755)  # a reader sees the old file or the new one
    write_bytes(_sidecar(library), json.dumps(record).encode())
    return library


@functools.cache
def _processor() -> str:
    """What identifies this machine's instruction set: its architecture and, where the system
    says, the processor's model and feature flags (``/proc/cpuinfo``)."""
    described = [platform.machine(), platform.processor()]
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as cpuinfo:
            for line in cpuinfo:
                field = line.split(":", 1)[0].strip().lower()
                if field in ("model name", "flags", "features", "cpu part"):
                    described.append(line.strip())
                if not line.strip():  # the first processor's block is enough
                    break
    except OSError:
        pass
    return "\n".join(described)


def _build(
    library_name: str, compiler: str, scratch: Path, link: tuple[str, ...] = ()
) -> bytes | str:
    """The compiled library's bytes (for this processor if the compiler can), or the
    compiler's complaint. ``link`` holds include and linker flags for the source's own
    dependencies."""
    complaint = ""
    for flags in ((*_COMPILE_FLAGS, *_HOST_FLAGS), _COMPILE_FLAGS):
        result = subprocess.run(  # relative names: the same source gives the same bytes
            [compiler, *flags, f"{library_name}.c", "-o", f"{library_name}.so", *link, "-lm"],
            capture_output=True,
            text=True,
            check=False,
            cwd=scratch,
        )
        if result.returncode == 0:
            return (scratch / f"{library_name}.so").read_bytes()
        complaint = result.stderr[:400]
    return complaint


def compile_to_c(function: ca.Function) -> ca.Function:
    """The same function, generated as C, compiled (or taken from the cache) and loaded."""
    return compile_library([function], function.name())[0]


def compile_library(functions: list[ca.Function], library_name: str) -> list[ca.Function]:
    """Generate several functions into one C file, compile it once (or reuse the cache), load.

    Falls back to the functions themselves, with a warning, when no C compiler is available, the
    compiler fails, no cache directory can be written, or ``SLIPPERY_BIPED_COMPILE=0`` is set.
    """
    compiler = _usable_compiler("CasADi functions run in its virtual machine")
    if compiler is None:
        return functions
    try:
        source = generate_c(functions, library_name)
        library = _source_library(source, library_name, compiler, ())
    except OSError as error:  # no scratch space for the generated C
        _warn_once("scratch", f"cannot generate C ({error}): using CasADi's VM (slower)")
        return functions
    if library is None:
        return functions
    return [ca.external(function.name(), str(library)) for function in functions]


def generate_c(functions: list[ca.Function], library_name: str) -> bytes:
    """CasADi's C source of ``functions``, in one file (no header, no main)."""
    with tempfile.TemporaryDirectory() as scratch:
        source_path = Path(scratch) / f"{library_name}.c"
        generator = ca.CodeGenerator(source_path.name, {"with_header": False})
        for function in functions:
            generator.add(function)
        generator.generate(scratch + os.sep)
        return source_path.read_bytes()


def compile_source(source: bytes, library_name: str, link: tuple[str, ...] = ()) -> Path | None:
    """A C source of our own (CasADi's generated code among it, if it likes), compiled with the
    flags of :func:`compile_library` and ``link``, cached the same way; None (with one warning)
    where there is no compiler, the build fails or no cache can be written, or compilation is
    switched off (``SLIPPERY_BIPED_COMPILE=0``)."""
    compiler = _usable_compiler(f"{library_name} runs uncompiled")
    if compiler is None:
        return None
    try:
        return _source_library(source, library_name, compiler, link)
    except OSError as error:  # no scratch space for the source
        _warn_once("scratch", f"cannot write {library_name}'s C source ({error})")
        return None


def _usable_compiler(fallback: str) -> str | None:
    """The C compiler to build with; None where compilation is switched off
    (``SLIPPERY_BIPED_COMPILE=0``) or there is no compiler (then one warning names the
    ``fallback``)."""
    if os.environ.get("SLIPPERY_BIPED_COMPILE", "1") == "0":
        return None
    compiler = _compiler()
    if compiler is None:
        _warn_once("compiler", f"no C compiler found: {fallback} (slower)")
    return compiler


def _source_library(
    source: bytes, library_name: str, compiler: str, link: tuple[str, ...]
) -> Path | None:
    """The intact cached library of a C source, built and stored if needed (None: no library)."""
    flags = " ".join((*_COMPILE_FLAGS, *_HOST_FLAGS, *link, _processor()))
    key = hashlib.sha256(source + flags.encode()).hexdigest()[:20]
    name = f"{library_name}_{key}.so"
    primary, fallback = cache_directory(), fallback_cache_directory()
    library = _cached(primary / name) or _cached(fallback / name)
    if library is not None:
        return library
    with tempfile.TemporaryDirectory() as scratch:
        (Path(scratch) / f"{library_name}.c").write_bytes(source)
        data = _build(library_name, compiler, Path(scratch), link)
    if isinstance(data, str):
        _warn_once(
            f"build:{library_name}", f"compiling {library_name} failed, it runs uncompiled: {data}"
        )
        return None
    return _store_somewhere(primary, fallback, name, data)


def _cached(library: Path) -> Path | None:
    """``library`` if it is there and intact; a damaged one is reported (and later replaced)."""
    try:
        if not library.exists():
            return None
    except OSError:  # an unreadable directory holds nothing we can use
        return None
    problem = _problem(library)
    if problem is None:
        return library
    if problem != "no sidecar":  # a library of an older version, not damage
        _warn_once(f"damaged:{library}", f"rebuilding the cached {library}: {problem}")
    return None


def _store_somewhere(primary: Path, fallback: Path, name: str, data: bytes) -> Path | None:
    """Store in the cache, else in the private fallback (one warning each); None if neither."""
    try:
        return _store(primary, name, data, private=False)
    except OSError as error:
        _warn_once(
            f"unwritable:{primary}",
            f"the compile cache {primary} cannot be written ({error}): using {fallback}",
        )
    try:
        return _store(fallback, name, data, private=True)
    except OSError as error:
        _warn_once(
            f"unwritable:{fallback}",
            f"no compile cache can be written ({error}): CasADi functions run in its virtual"
            " machine (slower)",
        )
    return None


def with_dense_outputs(function: ca.Function) -> ca.Function:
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
        function = with_dense_outputs(function)
        self._bind(function, compile_to_c(function) if compile else function)

    @classmethod
    def bundle(
        cls, functions: list[ca.Function], library_name: str, *, compile: bool = True
    ) -> list[CompiledFunction]:
        """Several functions compiled into one shared library (one compiler run)."""
        dense = [with_dense_outputs(function) for function in functions]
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

    def evaluate_at(self, *args: np.ndarray | float | Sequence[float]) -> list[np.ndarray]:
        """Evaluate at ``args`` and return the bound output arrays themselves (no copies: the
        next evaluation overwrites them). The inputs are not checked, as in a hot loop whose
        arrays have the inputs' sizes by construction; :meth:`__call__` checks them."""
        for target, value in zip(self.inputs, args, strict=True):
            target[...] = value
        self._evaluate()
        return self.outputs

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
