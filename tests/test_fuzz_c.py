"""The deterministic short slice of the step-function fuzzer (tests/fuzz/fuzz_step.py) for the
four-bar and the spatial elbow, every bundled law, under ASan/UBSan: random finite inputs give
finite outputs, NaN/Inf inputs give ERR_INPUT with the state unchanged byte for byte and the
next finite sample is accepted, overflowing inputs are rolled back.  The long run (10⁶ samples
per robot) is the command in docs/generated-c.md."""
import importlib.util
from pathlib import Path

import pytest

from roboadapt.codegen.generate import BUNDLED_LAWS

_spec = importlib.util.spec_from_file_location("fuzz_step", Path(__file__).parent / "fuzz" / "fuzz_step.py")
fuzz_step = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fuzz_step)


@pytest.mark.parametrize("robot", ["fourbar_arm", "spatial_elbow"])
def test_fuzz_slice(robot, tmp_path):
    counts = fuzz_step.run(robot, 10_000, seed=1, workdir=tmp_path, quiet=True)
    assert len(counts) == len(BUNDLED_LAWS)
    total = {k: sum(c[k] for c in counts.values()) for k in ("ok", "at_bound", "err_input", "err_output", "err_gain")}
    assert sum(total.values()) >= 9_900
    # every class of sample was exercised: accepted, held at a bound, rejected inputs,
    # overflowing outputs and failed factorizations
    assert all(v > 0 for v in total.values()), total
    assert all(c["err_input"] > 0 and c["ok"] > 0 for c in counts.values()), counts
