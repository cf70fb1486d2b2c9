"""The compile cache: damaged libraries are rebuilt, unwritable caches fall back, threads share it.

Every test uses a cache of its own (``SLIPPERY_BIPED_CACHE``), never the user's.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import warnings
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from slippery_biped_env.dynamics import compiled
from slippery_biped_env.dynamics.compiled import compile_to_c

pytestmark = pytest.mark.skipif(compiled._compiler() is None, reason="needs a C compiler")

#: Compiles and evaluates one small function in a fresh interpreter (nothing loaded before it).
_CHILD = """
import sys, casadi as ca
from slippery_biped_env.dynamics.compiled import compile_to_c
x = ca.SX.sym("x")
f = compile_to_c(ca.Function(sys.argv[1], [x], [ca.sin(x) * 3 + x]))
print(f.is_a("External"), float(f(0.5)))
"""
_VALUE = 3 * 0.479425538604203 + 0.5  # sin(0.5) * 3 + 0.5


def _child(cache: Path, name: str) -> subprocess.CompletedProcess:
    environment = {**os.environ, "SLIPPERY_BIPED_CACHE": str(cache)}
    return subprocess.run(
        [sys.executable, "-c", _CHILD, name],
        capture_output=True,
        text=True,
        env=environment,
        timeout=120,
        check=False,
    )


def _function(name: str) -> ca.Function:
    x = ca.SX.sym("x")
    return ca.Function(name, [x], [ca.sin(x) * 3 + x])


@pytest.fixture
def private_cache(tmp_path, monkeypatch):
    """A fresh cache, a fresh fallback and a fresh record of the warnings already given."""
    monkeypatch.setenv("SLIPPERY_BIPED_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(compiled.tempfile, "tempdir", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    monkeypatch.setattr(compiled, "_warned", set())
    return tmp_path


def _damage(library: Path, how: str) -> None:
    data = library.read_bytes()
    library.unlink()  # a new file, as a crashed or foreign writer would leave it
    damaged = {
        "truncated": data[: len(data) // 2],
        "zero_byte": b"",
        "garbage": bytes(range(256)) * (len(data) // 256),
    }[how]
    library.write_bytes(damaged)


@pytest.mark.parametrize("how", ["truncated", "zero_byte", "garbage"])
def test_a_damaged_library_is_rebuilt_not_loaded(private_cache, how):
    cache = private_cache / "cache"
    first = _child(cache, "cache_probe")
    assert first.returncode == 0, first.stderr
    assert first.stdout.split()[0] == "True"
    (library,) = cache.glob("cache_probe_*.so")
    size = library.stat().st_size
    assert compiled._problem(library) is None
    _damage(library, how)
    assert compiled._problem(library) is not None
    again = _child(cache, "cache_probe")
    assert again.returncode == 0, (
        f"the damaged library was loaded: {again.returncode} {again.stderr}"
    )
    assert "rebuilding the cached" in again.stderr
    external, value = again.stdout.split()
    assert external == "True" and float(value) == pytest.approx(_VALUE, rel=1e-15)
    assert library.stat().st_size == size and compiled._problem(library) is None


def test_a_library_without_its_sidecar_is_rebuilt_silently(private_cache):
    cache = private_cache / "cache"
    assert _child(cache, "cache_probe").returncode == 0
    (library,) = cache.glob("cache_probe_*.so")
    compiled._sidecar(library).unlink()  # as an older version of the package left it
    again = _child(cache, "cache_probe")
    assert again.returncode == 0 and "rebuilding" not in again.stderr
    assert compiled._problem(library) is None


def test_an_unwritable_cache_falls_back_to_a_private_directory_with_one_warning(
    private_cache, monkeypatch
):
    blocker = private_cache / "a_file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("SLIPPERY_BIPED_CACHE", str(blocker / "cache"))  # cannot be created
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        functions = [compile_to_c(_function(f"fallback_{i}")) for i in range(3)]
    assert [str(w.message) for w in caught if "cannot be written" in str(w.message)] == [
        next(str(w.message) for w in caught)
    ]
    assert len(caught) == 1
    fallback = compiled.fallback_cache_directory()
    assert fallback.parent == private_cache / "tmp"
    assert len(list(fallback.glob("fallback_*.so"))) == 3
    assert oct(fallback.stat().st_mode & 0o777) == oct(0o700)
    for function in functions:
        assert function.is_a("External")
        assert float(function(0.5)) == pytest.approx(_VALUE, rel=1e-15)


def test_with_no_writable_cache_at_all_the_functions_run_in_the_vm(private_cache, monkeypatch):
    blocker = private_cache / "a_file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("SLIPPERY_BIPED_CACHE", str(blocker / "cache"))
    monkeypatch.setattr(compiled, "fallback_cache_directory", lambda: blocker / "tmp")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        function = compile_to_c(_function("vm_only"))
    messages = [str(w.message) for w in caught]
    assert len(messages) == 2 and "virtual machine" in messages[-1]
    assert not function.is_a("External")
    assert float(function(0.5)) == pytest.approx(_VALUE, rel=1e-15)


def test_four_threads_compiling_the_same_new_function_at_once(private_cache):
    barrier = threading.Barrier(4)
    results: list[float] = []
    errors: list[BaseException] = []

    def work() -> None:
        try:
            function = _function("raced")
            barrier.wait()
            loaded = compile_to_c(function)
            assert loaded.is_a("External")
            results.append(float(loaded(0.5)))
        except BaseException as error:
            errors.append(error)

    threads = [threading.Thread(target=work) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=120)
    assert not errors, errors
    assert results == pytest.approx([_VALUE] * 4, rel=1e-15)
    files = sorted(p.name for p in (private_cache / "cache").iterdir())
    assert len(files) == 2 and files[1] == files[0] + ".json"  # no temporary left behind
    assert compiled._problem(private_cache / "cache" / files[0]) is None


def _chain_like(name: str) -> ca.Function:
    """Enough arithmetic for a vectorising compiler to reorder, were it allowed to."""
    x = ca.SX.sym("x", 8)
    terms = [
        ca.sin(x[i]) * x[(i + 1) % 8] + ca.cos(x[(i + 3) % 8]) / (1 + x[i] ** 2) for i in range(8)
    ]
    return ca.Function(name, [x], [ca.vertcat(*terms), ca.sum1(ca.vertcat(*terms))])


def test_a_library_for_this_processor_gives_the_portable_library_s_numbers_bit_for_bit(
    private_cache, monkeypatch
):
    x = ca.DM(np.random.default_rng(0).normal(size=8))
    tuned = compile_to_c(_chain_like("tuned"))
    monkeypatch.setattr(compiled, "_HOST_FLAGS", ())
    portable = compile_to_c(_chain_like("portable"))
    assert tuned.is_a("External") and portable.is_a("External")
    for a, b in zip(tuned(x), portable(x), strict=True):
        assert np.array_equal(np.asarray(a), np.asarray(b))


def test_a_compiler_that_rejects_the_host_flags_builds_without_them(private_cache, monkeypatch):
    wrapper = private_cache / "picky-cc"
    wrapper.write_text(
        f'#!/bin/sh\nfor a in "$@"; do [ "$a" = "-march=native" ] && exit 1; done\n'
        f'exec {compiled._compiler()} "$@"\n'
    )
    wrapper.chmod(0o755)
    monkeypatch.setenv("CC", str(wrapper))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no fallback to the VM, no warning
        function = compile_to_c(_function("picky"))
    assert function.is_a("External")
    assert float(function(0.5)) == pytest.approx(_VALUE, rel=1e-15)


def test_the_cache_keeps_one_library_per_kind_of_processor(private_cache, monkeypatch):
    compile_to_c(_function("shared_home"))
    monkeypatch.setattr(compiled, "_processor", lambda: "another machine")
    compile_to_c(_function("shared_home"))
    libraries = [p for p in (private_cache / "cache").iterdir() if p.suffix == ".so"]
    assert len(libraries) == 2
