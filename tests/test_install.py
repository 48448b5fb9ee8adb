"""The C++ package as a consumer sees it: install, find_package, build, run — and a wheel that does
not scatter the C++ install into site-packages.

test_cpp_consumer_builds_against_the_installed_package configures the top-level project (no
Python module) into a temporary build tree, installs it into a temporary prefix, checks the
installed layout, then configures examples/cpp — a project that knows deltaest only through
find_package(deltaest CONFIG REQUIRED) — with CMAKE_PREFIX_PATH=<prefix> and nothing else, builds
it, runs the 1 kHz control-loop program and checks what it prints: AKF compensation must beat PD
alone. Then a controller-side consumer that links deltaest::deltaest alone (no simulator) runs
an AKF on a known disturbance. About a minute on 2 cores (Ninja, -j2).

DELTAEST_CPP_BUILD_DIR may name a Release build tree of this source, built without the Python
module (scripts/test.sh passes its build/cpp-tests): the test then installs from that tree
instead of compiling the library a second time. The tree is checked first: this source, Release,
no ISA flags.
"""

from __future__ import annotations

import importlib.metadata
import os
import re
import shutil
import subprocess
import sysconfig
from pathlib import Path, PurePosixPath

import pytest

REPO = Path(__file__).resolve().parent.parent
CMAKE = shutil.which("cmake")
NINJA = shutil.which("ninja")


def _run(cmd: list[str], cwd: Path | None = None, timeout: float = 600) -> str:
    proc = subprocess.run(
        cmd, check=False, cwd=cwd, capture_output=True, text=True, timeout=timeout
    )
    if proc.returncode != 0:
        raise AssertionError(
            f"command failed ({proc.returncode}): {' '.join(cmd)}\n"
            f"--- stdout ---\n{proc.stdout[-4000:]}\n--- stderr ---\n{proc.stderr[-4000:]}"
        )
    return proc.stdout


def _generator() -> list[str]:
    return ["-G", "Ninja"] if NINJA else []


def _cmake_cache(build: Path) -> dict[str, str]:
    """The entries of BUILD/CMakeCache.txt (NAME:TYPE=VALUE), by name."""
    path = build / "CMakeCache.txt"
    assert path.is_file(), f"{build} is not a configured CMake build tree (no CMakeCache.txt)"
    entries: dict[str, str] = {}
    for line in path.read_text().splitlines():
        m = re.match(r"^([A-Za-z_][A-Za-z0-9_.+-]*):[A-Z]+=(.*)$", line)
        if m:
            entries[m.group(1)] = m.group(2)
    return entries


def _configure(source: Path, build: Path, *options: str) -> str:
    assert CMAKE is not None
    return _run([CMAKE, "-S", str(source), "-B", str(build), *_generator(), *options])


@pytest.mark.skipif(CMAKE is None, reason="cmake is not installed")
def test_cpp_consumer_builds_against_the_installed_package(tmp_path: Path) -> None:
    assert CMAKE is not None
    prefix, app_build = tmp_path / "prefix", tmp_path / "app"
    jobs = ["-j", "2"]

    # 1. Configure, build and install the library alone, or install a given build tree of it.
    given = os.environ.get("DELTAEST_CPP_BUILD_DIR")
    if given:
        build = Path(given)
        cache = _cmake_cache(build)
        assert Path(cache["CMAKE_HOME_DIRECTORY"]).resolve() == REPO, (
            f"DELTAEST_CPP_BUILD_DIR={given} is a build of {cache['CMAKE_HOME_DIRECTORY']}, "
            f"not of {REPO}"
        )
        for key, want in (
            ("CMAKE_BUILD_TYPE", "Release"),
            ("DELTAEST_BUILD_PYTHON", "OFF"),
            ("DELTAEST_ARCH_FLAGS", ""),
        ):
            assert cache.get(key, "") == want, (
                f"DELTAEST_CPP_BUILD_DIR={given} has {key}={cache.get(key)!r}; "
                f"this test needs {want!r}"
            )
    else:
        build = tmp_path / "build"
        _configure(
            REPO,
            build,
            "-DCMAKE_BUILD_TYPE=Release",
            "-DDELTAEST_BUILD_PYTHON=OFF",
            "-DDELTAEST_BUILD_TESTS=OFF",
            "-DDELTAEST_BUILD_BENCH=OFF",
            "-DDELTAEST_BUILD_EXAMPLES=OFF",
        )
    # The installed libraries only: a given tree may hold test programs that are not built
    # (scripts/test.sh builds the real-time tests there, not the whole suite).
    _run([CMAKE, "--build", str(build), "--target", "deltaest", "deltaest_sim", *jobs])
    # The library directory the tree was configured with (GNUInstallDirs: lib, lib64 or
    # lib/<multiarch>), below whatever prefix it is installed into.
    libdir = _cmake_cache(build).get("CMAKE_INSTALL_LIBDIR", "lib")
    _run([CMAKE, "--install", str(build), "--prefix", str(prefix)])

    # 2. The installed layout.
    for rel in (
        "include/deltaest/deltaest.hpp",
        "include/deltaest/version.hpp",
        "include/deltaest/estimation/akf.hpp",
        "include/deltaest/sim.hpp",
        f"{libdir}/libdeltaest.a",
        f"{libdir}/libdeltaest_sim.a",
        f"{libdir}/cmake/deltaest/deltaestConfig.cmake",
        f"{libdir}/cmake/deltaest/deltaestConfigVersion.cmake",
        f"{libdir}/cmake/deltaest/deltaestTargets.cmake",
    ):
        assert (prefix / rel).is_file(), f"{rel} missing from the install prefix"
    # The benchmark baseline and the bindings are not part of the C++ package.
    assert not list(prefix.rglob("akf_naive.hpp"))
    assert not list(prefix.rglob("_core*"))
    # Two libraries: the controller side holds no simulator code (docs/architecture.md).
    nm = shutil.which("nm")
    if nm is not None:
        core_symbols = _run([nm, "-C", str(prefix / libdir / "libdeltaest.a")])
        sim_symbols = _run([nm, "-C", str(prefix / libdir / "libdeltaest_sim.a")])
        assert "deltaest::simulate" not in core_symbols
        assert "deltaest::simulate" in sim_symbols
    # The default package is portable: no instruction-set flags imposed on its users.
    targets = (prefix / libdir / "cmake/deltaest/deltaestTargets.cmake").read_text()
    assert not re.search(r"-march|-mcpu|-mavx", targets), targets

    # 3. The consumer project, with the installed prefix as its only hint.
    _configure(
        REPO / "examples" / "cpp",
        app_build,
        f"-DCMAKE_PREFIX_PATH={prefix}",
        "-DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF",
    )
    cache = (app_build / "CMakeCache.txt").read_text()
    found = re.search(r"^deltaest_DIR:PATH=(.*)$", cache, re.MULTILINE)
    assert found is not None, "find_package(deltaest) did not record deltaest_DIR"
    assert Path(found.group(1)).resolve() == (prefix / libdir / "cmake" / "deltaest").resolve()
    _run([CMAKE, "--build", str(app_build), *jobs])

    # 4. Run it: 3 s of the paper trajectory, PD alone and PD + AKF compensation.
    exe = app_build / ("app.exe" if os.name == "nt" else "app")
    out = _run([str(exe), "--duration", "3"], timeout=120)
    m = re.search(r"^summary: rms_pd=(\S+) rms_akf=(\S+) worst_step_us=(\S+)$", out, re.MULTILINE)
    assert m is not None, f"no summary line in the program's output:\n{out}"
    rms_pd, rms_akf, worst_us = (float(g) for g in m.groups())
    assert 0.0 < rms_akf < rms_pd, out
    # The compensation is not a marginal effect: the paper's Figure 6 against Figure 4.
    assert rms_akf < 0.5 * rms_pd, out
    assert worst_us > 0.0, out

    # 5. A controller-side consumer: only deltaest::deltaest, whose headers need no simulator.
    core_src = tmp_path / "core_app"
    core_src.mkdir()
    (core_src / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.18)\n"
        "project(core_app LANGUAGES CXX)\n"
        "find_package(deltaest CONFIG REQUIRED)\n"
        "add_executable(core_app main.cpp)\n"
        "target_link_libraries(core_app PRIVATE deltaest::deltaest)\n"
    )
    # A known disturbance on the inertia-only plant Ī θ̈ + ζ = τ (θ̈ = 0, so ζ = τ): the AKF of
    # the default loop must find it, and so must the six-joint AKF (one inertia per joint; the
    # library's compiled AkfN<double, 6>) on six such joints.
    (core_src / "main.cpp").write_text(
        "#include <cstdio>\n"
        "#include <deltaest/deltaest.hpp>\n"
        "int main() {\n"
        "  using namespace deltaest;\n"
        "  Akf<double> akf;\n"
        "  if (akf.configure(AkfConfig<double>(), DeltaRobot<double>().nominal_inertia(), 1e-3)"
        " != Status::kOk) return 1;\n"
        "  const Vec3<double> tau(0.5, -0.2, 0.1);\n"
        "  for (int k = 0; k < 5000; ++k) {\n"
        "    if (akf.step(MeasVec<double>::Zero(), tau) != Status::kOk) return 1;\n"
        "  }\n"
        "  AkfConfig<double> bad;\n"
        "  bad.n_r = 1;\n"
        "  if (akf.configure(bad, 1e-3, 1e-3) != Status::kInvalidConfig) return 1;\n"
        "  std::printf(\"zeta_hat=%.6f %.6f %.6f\\n\", akf.estimate()(0), akf.estimate()(1),"
        " akf.estimate()(2));\n"
        "  JointVec<double, 6> inertia, tau6;\n"
        "  inertia << 8e-3, 4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4;\n"
        "  tau6 << 1.0, -2.0, 0.5, 0.2, -0.1, 0.05;\n"
        "  AkfN<double, 6> arm;\n"
        "  if (arm.configure(AkfN<double, 6>::Config(), inertia, 1e-3) != Status::kOk) return 1;\n"
        "  for (int k = 0; k < 5000; ++k) {\n"
        "    if (arm.step(AkfN<double, 6>::MVec::Zero(), tau6) != Status::kOk) return 1;\n"
        "  }\n"
        "  std::printf(\"zeta6=\");\n"
        "  for (int j = 0; j < 6; ++j) std::printf(\" %.6f\", arm.estimate()(j));\n"
        "  std::printf(\"\\n\");\n"
        "  return 0;\n"
        "}\n"
    )
    core_build = tmp_path / "core_build"
    _configure(core_src, core_build, f"-DCMAKE_PREFIX_PATH={prefix}")
    _run([CMAKE, "--build", str(core_build), *jobs])
    if NINJA:  # the link line names the core library alone
        assert "libdeltaest_sim" not in (core_build / "build.ninja").read_text()
    core_out = _run([str(core_build / "core_app")], timeout=60)
    lines = dict(line.split("=", 1) for line in core_out.splitlines() if "=" in line)
    zeta = [float(v) for v in lines["zeta_hat"].split()]
    assert zeta == pytest.approx([0.5, -0.2, 0.1], abs=1e-2), core_out
    zeta6 = [float(v) for v in lines["zeta6"].split()]
    assert zeta6 == pytest.approx([1.0, -2.0, 0.5, 0.2, -0.1, 0.05], abs=1e-2), core_out


@pytest.mark.skipif(CMAKE is None, reason="cmake is not installed")
def test_arch_flags_are_part_of_the_exported_interface(tmp_path: Path) -> None:
    """DELTAEST_ARCH_FLAGS must reach every user of the package, not only libdeltaest.a: Eigen's
    member alignment depends on the vector width, so a consumer compiled without the flags would
    disagree with the library about the layout of its objects. Configure only (no build): the
    export file is written at generate time."""
    assert CMAKE is not None
    build = tmp_path / "build"
    _configure(
        REPO,
        build,
        "-DDELTAEST_BUILD_PYTHON=OFF",
        "-DDELTAEST_ARCH_FLAGS=-march=x86-64-v3 -mtune=generic",
    )
    exported = list((build / "CMakeFiles" / "Export").rglob("deltaestTargets.cmake"))
    assert len(exported) == 1, exported
    options = re.search(r'INTERFACE_COMPILE_OPTIONS "([^"]*)"', exported[0].read_text())
    assert options is not None, "the exported target has no INTERFACE_COMPILE_OPTIONS"
    # Both flags, as separate options (separate_arguments), in order.
    assert options.group(1).split(";") == ["-march=x86-64-v3", "-mtune=generic"]


def test_wheel_does_not_scatter_cpp_install_files() -> None:
    try:
        files = importlib.metadata.files("deltaest")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("deltaest is not installed as a distribution")
    if files is None:
        pytest.skip("the deltaest distribution lists no files (RECORD missing)")
    site = Path(sysconfig.get_paths()["purelib"])
    bad = []
    for f in files:
        parts = PurePosixPath(str(f)).parts
        if not parts:
            continue
        # Relative to site-packages: nothing in an include/ or lib/ folder at its root (where
        # cmake --install rules would land without the SKBUILD guard), nothing from the C++
        # package anywhere (headers, the static library, the CMake package files).
        if parts[0] in ("include", "lib", "lib64", "share") or (
            parts[-1].endswith(".hpp")
            or parts[-1].startswith("libdeltaest")
            or parts[-1].startswith("deltaestConfig")
            or parts[-1] == "deltaestTargets.cmake"
        ):
            bad.append(str(f))
    assert not bad, f"the installed wheel put C++ install files into {site}: {bad}"
    # The extension module is inside the package.
    assert any(
        PurePosixPath(str(f)).parts[:1] == ("deltaest",) and "_core" in str(f) for f in files
    ), "deltaest/_core extension missing from the distribution"
    # And on disk: site-packages has no include/deltaest or lib/cmake/deltaest.
    for rel in ("include/deltaest", "lib/cmake/deltaest", "lib/libdeltaest.a"):
        assert not (site / rel).exists(), f"{site / rel} exists"
