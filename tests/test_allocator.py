"""The allocator settings of a clpr process: applied by the CLI's entry on glibc, recorded with
each step's machine, and left alone when the user opts out."""

import os
import subprocess
import sys

import pytest

PROBE = (
    "import sys; from clpr import allocator, machine; before = allocator.state(); "
    "after = allocator.tune(); print(before, '|', after, '|', machine.describe('cpu')['allocator'])"
)


def _probe(**env) -> list[str]:
    out = subprocess.run(
        [sys.executable, "-c", PROBE], env={**os.environ, **env}, capture_output=True,
        text=True, check=True,
    ).stdout  # fmt: skip
    return [part.strip() for part in out.split("|")]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_tune_keeps_freed_memory_on_glibc_and_the_machine_record_says_so():
    import platform

    if platform.libc_ver()[0] != "glibc":
        pytest.skip("not glibc")
    before, after, recorded = _probe()
    assert before == "default"  # importing clpr changes nothing
    assert after == recorded == "glibc, freed memory kept"


def test_clpr_malloc_default_leaves_the_allocator_alone():
    assert _probe(CLPR_MALLOC="default") == ["default", "default", "default"]
