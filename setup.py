"""The build steps pyproject.toml cannot state: the data folders, and the optional compiled core.

``urdf/``, ``constraints/``, ``examples/`` and ``benchmarks/`` stay at the top of the checkout;
a (non-editable) build copies them into the package as ``holoforce/_data/<folder>``, where
:mod:`holoforce.resources` finds them. An editable install copies nothing: the package then
reads the checkout's folders themselves (rfc/0011-packaging.md).

The compiled core ``holoforce._core`` (``cpp/``, rfc/0008-performance.md) is built against the
Pinocchio, Boost and Eigen of the build environment's cmeel wheels (``pin``, ``cmeel-eigen``).
Its build is optional: any failure (no compiler, no headers) prints one warning line and the
install goes on; the Python path then runs, and ``simulation.backend = "auto"`` says why.
Set ``HOLOFORCE_NO_CORE=1`` to skip it. Everything else is in pyproject.toml.
"""

import hashlib
import os
import shutil
import subprocess
import sys
import sysconfig
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
DATA_FOLDERS = ("urdf", "constraints", "examples", "benchmarks")  # = holoforce.resources
IGNORE = shutil.ignore_patterns("__pycache__", "*.py[cod]", ".*")


class build_py_with_data(build_py):  # noqa: N801 (a setuptools command's name)
    """``build_py``, then the data folders copied into ``<build_lib>/holoforce/_data/``."""

    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        target = Path(self.build_lib) / "holoforce" / "_data"
        shutil.rmtree(target, ignore_errors=True)  # no stale files from an earlier build
        for folder in DATA_FOLDERS:
            source = HERE / folder
            if not source.is_dir():
                raise FileNotFoundError(f"{source} is missing: the wheel needs {folder}/")
            shutil.copytree(source, target / folder, ignore=IGNORE)


#: The compiled core's sources (also the Makefile's PACKAGING: a change reinstalls).
#: One source file per part (signal, constraint with its kinds/, law, plant, loop), each with
#: its binding file in bind/; kinematics.cpp, model.cpp, regressor_products.cpp (the law's
#: recursion, Pinocchio's spatial algebra) and floor.cpp include Pinocchio.
#: The slowest to compile come first: the build compiles them on a pool of one worker per core
#: in this order (distutils hands them over sorted by name), so a long unit started last would
#: leave the other cores idle (floor.cpp and kinematics.cpp, ≈ 100 CPU-s each, instantiate
#: Pinocchio's crba; the bindings, pybind11's templates).
CORE_SOURCES = [
    "cpp/floor.cpp",  # the C++ floor that `holoforce bench` times (includes Pinocchio too)
    "cpp/kinematics.cpp", "cpp/constraint.cpp", "cpp/regressor_products.cpp",
    "cpp/bind/law.cpp", "cpp/law.cpp", "cpp/bind/constraint.cpp", "cpp/bind/plant.cpp",
    "cpp/bind/loop.cpp", "cpp/bind/signal.cpp", "cpp/bind/module.cpp",
    "cpp/plant.cpp", "cpp/loop.cpp", "cpp/law_extensions.cpp", "cpp/stiction.cpp",
    "cpp/model.cpp", "cpp/signal.cpp",
]  # fmt: skip


def compile_rank(source: str) -> int:
    """A source's place in :data:`CORE_SOURCES` (the start order of the parallel build)."""
    name = Path(source).as_posix()
    return CORE_SOURCES.index(name) if name in CORE_SOURCES else len(CORE_SOURCES)


CORE_HEADERS = sorted(str(p.relative_to(HERE)) for p in (HERE / "cpp").rglob("*.hpp"))


def cmeel_prefix() -> Path | None:
    """The ``cmeel.prefix`` folder holding Pinocchio's headers (the ``pin`` wheel's), or None."""
    for entry in sys.path:
        prefix = Path(entry or ".") / "cmeel.prefix"
        if (prefix / "include" / "pinocchio" / "config.hpp").is_file():
            return prefix.resolve()
    return None


def core_extension() -> Extension:
    """``holoforce._core``: one module, one translation unit per part and per binding file
    (kinematics.cpp, model.cpp and floor.cpp include Pinocchio), -O2, no FMA contraction (the
    rounding of each expression is
    that of its C++ text on every machine, rfc/0008-performance.md)."""
    prefix = cmeel_prefix()
    include = [] if prefix is None else [str(prefix / "include"), str(prefix / "include/eigen3")]
    libdir = [] if prefix is None else [str(prefix / "lib")]
    try:
        import pybind11

        include.append(pybind11.get_include())
    except ImportError:
        pass
    return Extension(
        "holoforce._core",
        sources=CORE_SOURCES,
        depends=CORE_HEADERS,
        include_dirs=include,
        library_dirs=libdir,
        libraries=["pinocchio_default", "boost_serialization"],
        define_macros=[
            ("PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", None),
            ("BOOST_MPL_LIMIT_LIST_SIZE", "30"),
            ("BOOST_MPL_LIMIT_VECTOR_SIZE", "30"),
            ("BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", None),
            ("NDEBUG", None),
        ],
        extra_compile_args=["-std=c++17", "-O2", "-g0", "-ffp-contract=off", "-fvisibility=hidden",
                            "-Wno-deprecated-declarations"],
        # A wheel finds libpinocchio beside it in site-packages; an editable build where it was
        # at build time; and either finds it already loaded once pinocchio is imported (the
        # loader matches the soname), which holoforce.simulation.compiled does first.
        extra_link_args=["-Wl,-rpath,$ORIGIN/../cmeel.prefix/lib"]
        + [f"-Wl,-rpath,{d}" for d in libdir],
        language="c++",
    )


#: Built cores by content key (build/ is ignored by git): a second build of the same sources with
#: the same flags, Python, compiler and Pinocchio/Boost/Eigen headers copies the module instead
#: of compiling it again (CI's wheel stage after `make test`, a reinstall after a pyproject edit).
CORE_CACHE = HERE / "build" / "core-cache"

#: Header files whose contents identify the versions compiled against (paths differ per build
#: environment, so the key hashes contents, not folders).
VERSION_HEADERS = (
    "pinocchio/config.hpp",
    "boost/version.hpp",
    "eigen3/Eigen/src/Core/util/Macros.h",
)


def core_key(ext: Extension, compiler: list[str]) -> str:
    """A hash of everything the compiled core depends on, but not of where it lies."""
    digest = hashlib.sha256()
    for name in sorted(ext.sources + ext.depends):
        digest.update(name.encode() + (HERE / name).read_bytes())
    prefix = cmeel_prefix()
    for name in VERSION_HEADERS:
        header = None if prefix is None else prefix / "include" / name
        digest.update(name.encode() + (header.read_bytes() if header and header.is_file() else b""))
    flags = (ext.define_macros, ext.extra_compile_args, ext.libraries, sys.version)
    digest.update(repr(flags).encode() + sysconfig.get_config_var("EXT_SUFFIX").encode())
    version = subprocess.run([compiler[0], "--version"], capture_output=True, text=True).stdout
    digest.update(version.encode())
    return digest.hexdigest()[:24]


class optional_build_ext(build_ext):  # noqa: N801 (a setuptools command's name)
    """``build_ext`` that never fails the install: a failed core build is one warning line."""

    def run(self):
        if os.environ.get("HOLOFORCE_NO_CORE"):
            self._skip("HOLOFORCE_NO_CORE is set")
            return
        if cmeel_prefix() is None:
            self._skip("Pinocchio's headers (the pin wheel's cmeel.prefix) are not installed")
            return
        start = time.perf_counter()
        try:
            super().run()
        except Exception as exc:  # CompileError, LinkError, a missing compiler, ...
            self._skip(f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}")
            return
        print(f"holoforce: compiled core built in {time.perf_counter() - start:.0f} s")

    def build_extension(self, ext: Extension) -> None:
        """The core from the build cache when its key is there, else compiled (its translation
        units in parallel, one per core) and then cached."""
        target = Path(self.get_ext_fullpath(ext.name))
        cached = CORE_CACHE / (core_key(ext, self.compiler.compiler_so) + target.suffix)
        target.parent.mkdir(parents=True, exist_ok=True)
        if cached.is_file():
            # A fresh mtime: an editable install copies the module into the source tree only
            # when it is newer than the one there (copy2 kept the cache's older time, so going
            # back to older sources silently kept a newer in-place module).
            shutil.copy(cached, target)
            print(f"holoforce: compiled core taken from the build cache ({cached.name})")
            return
        compile_one = self.compiler.compile

        def compile_parallel(sources, **kwargs):
            # distutils sorts the sources by name (a reproducible link line): they start in
            # CORE_SOURCES' order instead, and the objects come back in the order given
            slowest_first = sorted(sources, key=compile_rank)
            workers = max(1, min(len(sources), os.cpu_count() or 1))
            with ThreadPoolExecutor(workers) as pool:
                parts = pool.map(lambda source: compile_one([source], **kwargs), slowest_first)
                objects = dict(zip(slowest_first, parts, strict=True))
            return [obj for source in sources for obj in objects[source]]

        self.compiler.compile = compile_parallel
        try:
            super().build_extension(ext)
        finally:
            self.compiler.compile = compile_one
        CORE_CACHE.mkdir(parents=True, exist_ok=True)
        partial = cached.with_suffix(".tmp")
        shutil.copy2(target, partial)
        partial.replace(cached)  # whole or not at all

    def _skip(self, reason: str) -> None:
        self.extensions = []  # nothing for an editable or wheel build to copy
        print(
            f"WARNING: holoforce: the compiled core was not built ({reason}); the Python path "
            "will be used",
            file=sys.stderr,
        )


setup(
    cmdclass={"build_py": build_py_with_data, "build_ext": optional_build_ext},
    ext_modules=[core_extension()],
)
