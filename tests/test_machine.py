"""What a record says a number was measured on, read from /proc/cpuinfo text written here."""

from __future__ import annotations

from clpr.machine import NUMERICS, cpu_flags, cpu_id, cpu_model, numerics_of

TWO_CPUS = """processor\t: 0
vendor_id\t: AuthenticAMD
cpu family\t: 26
model\t\t: 2
model name\t: AMD EPYC
stepping\t: 1
flags\t\t: fpu sse avx2 fma avx512f avx512_bf16 avx512_vnni

processor\t: 1
vendor_id\t: AuthenticAMD
cpu family\t: 25
model\t\t: 17
model name\t: AMD EPYC
stepping\t: 0
flags\t\t: fpu sse avx2 fma
"""


def test_the_cpu_is_named_by_its_model_its_kernel_flags_and_its_family():
    assert cpu_model(TWO_CPUS) == "AMD EPYC"
    assert cpu_flags(TWO_CPUS) == ["avx2", "fma", "avx512f", "avx512_vnni", "avx512_bf16"]
    # the first CPU's generation, which a virtual machine's model name may hide
    assert cpu_id(TWO_CPUS) == "family 26 model 2 stepping 1"
    assert cpu_id("processor\t: 0\nmodel name\t: Neoverse\n") is None  # no x86 fields
    assert cpu_id("") is None


def test_what_decides_a_runs_numbers_leaves_the_generation_out():
    entry = {"cpu": "AMD EPYC", "cpu_id": "family 26 model 2 stepping 1", "threads": 1,
             "cpu_flags": ["avx2"], "kernels": "AVX2", "gpu": None,
             "precision": "fp32"}  # fmt: skip
    assert "cpu_id" not in NUMERICS
    assert numerics_of(entry) == {"cpu": "AMD EPYC", "cpu_flags": ["avx2"], "kernels": "AVX2",
                                  "gpu": None, "precision": "fp32"}  # fmt: skip
