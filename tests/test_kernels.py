"""The pinned floating-point kernels (``mcexp.kernels``): importing mcexp first gives NumPy
without its AVX-512 paths and OpenBLAS with its Haswell kernels, the results a process gets
with those settings made by hand, on any x86-64 processor with AVX2."""

import json
import os
import subprocess
import sys

import pytest

import mcexp

# exp and log (NumPy's own SIMD paths) and a matrix product and a solve (OpenBLAS): the
# computations whose last bits move between AVX2 and AVX-512 kernels
FINGERPRINT = """
import hashlib, json, numpy as np, scipy.linalg
from numpy._core._multiarray_umath import __cpu_features__
rng = np.random.default_rng(0)
a, b = rng.standard_normal((300, 300)), rng.standard_normal((300, 300))
x = 3 * rng.standard_normal(10_000)
values = {"exp": np.exp(x), "log": np.log(np.abs(x)), "matmul": a @ b,
          "solve": scipy.linalg.solve(a, b)}
print(json.dumps({"kernels": kernels, "x86_v4": bool(__cpu_features__.get("X86_V4")),
                  **{k: hashlib.sha256(v.tobytes()).hexdigest() for k, v in values.items()}}))
"""
FUNCTIONS = ("exp", "log", "matmul", "solve")
PINNED_VARS = ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES", "MCEXP_NATIVE_KERNELS")
HAS_AVX512 = "avx512f" in mcexp._cpu_flags()
needs_avx512 = pytest.mark.skipif(not HAS_AVX512, reason="no AVX-512 here")

needs_v3 = pytest.mark.skipif(
    not (mcexp._avx2_fma() and mcexp._numpy_names_x86_v3()),
    reason="the kernels are pinned on x86-64 processors with AVX2 and FMA, NumPy 2.4 or later",
)


def _run(prelude: str, **env: str) -> dict:
    """The fingerprint in a fresh interpreter after ``prelude``, with none of the pinning
    variables set but those in ``env``."""
    clean = {k: v for k, v in os.environ.items() if k not in PINNED_VARS}
    code = prelude + FINGERPRINT
    proc = subprocess.run(
        [sys.executable, "-c", code],
        env={**clean, **env},
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout)


WITH_MCEXP = "import mcexp, os; kernels = [mcexp.kernels(), os.environ.get('OPENBLAS_CORETYPE')]\n"
WITHOUT = "kernels = None\n"


@needs_v3
def test_importing_mcexp_first_gives_the_results_of_the_settings_made_by_hand():
    pinned = _run(WITH_MCEXP)
    by_hand = _run(
        WITHOUT,
        OPENBLAS_CORETYPE=mcexp.OPENBLAS_CORE,
        NPY_DISABLE_CPU_FEATURES=mcexp.NUMPY_ABOVE_X86_V3,
    )
    assert pinned["kernels"][0]["pinned"] is True
    assert pinned["kernels"][1] == "Haswell" and not pinned["x86_v4"]
    assert {k: pinned[k] for k in FUNCTIONS} == {k: by_hand[k] for k in FUNCTIONS}


@needs_avx512
@needs_v3
def test_on_an_avx512_processor_its_own_kernels_round_otherwise():
    """What the pin is for: here the processor's own kernels give other bits."""
    pinned = _run(WITH_MCEXP)
    native = _run(WITH_MCEXP, MCEXP_NATIVE_KERNELS="1")
    assert native["kernels"][0] == {"pinned": False, "why": "MCEXP_NATIVE_KERNELS=1"}
    assert native["kernels"][1] is None and native["x86_v4"]
    differ = [k for k in FUNCTIONS if pinned[k] != native[k]]
    assert differ, "every fingerprint alike: the pin changes nothing on this processor"


@needs_v3
def test_a_kernel_the_user_chose_is_kept():
    mine = _run(WITH_MCEXP, OPENBLAS_CORETYPE="Sandybridge")
    assert mine["kernels"][1] == "Sandybridge"
    assert mine["kernels"][0] == {"pinned": True, "why": "NumPy to x86-64-v3, OpenBLAS Sandybridge"}


@needs_v3
def test_numpy_imported_before_mcexp_keeps_its_kernels_and_says_so():
    late = _run("import numpy\n" + WITH_MCEXP)
    assert late["kernels"][0]["pinned"] is False
    assert "imported before mcexp" in late["kernels"][0]["why"]
    assert late["x86_v4"] == HAS_AVX512  # not disabled


@needs_v3
@pytest.mark.slow
def test_bench_times_the_pinned_update_against_the_processors_own(capsys):
    """``mcexp bench --kernels``: two workers, one per kind of kernel, each timing real
    updates; the ratio is of the times it prints."""
    from mcexp.studies import bench

    bench.main(["--kernels", "--quick", "--repeat", "2", "--threads", "1"])
    stdout = capsys.readouterr().out
    result = json.loads(stdout.strip().splitlines()[-1])
    assert result["scenarios"] == 4 and "(R = 15, S = 4, 1 threads)" in stdout
    assert result["pinned"]["pinned"] is True
    assert result["native"] == {"pinned": False, "why": "MCEXP_NATIVE_KERNELS=1"}
    assert result["pinned_update_s"] > 0 and result["native_update_s"] > 0
    assert result["pinned_over_native"] == pytest.approx(
        result["pinned_update_s"] / result["native_update_s"]
    )


@needs_avx512
@needs_v3
def test_a_numpy_setting_of_the_users_that_keeps_avx512_is_reported_unpinned():
    mine = _run(
        WITH_MCEXP + "import numpy\nkernels[0] = mcexp.kernels()\n",
        NPY_DISABLE_CPU_FEATURES="AVX512_SPR",
    )
    assert mine["x86_v4"] and mine["kernels"][0]["pinned"] is False
    assert mine["kernels"][0]["why"].startswith("NumPy dispatches to X86_V4")
