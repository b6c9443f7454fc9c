"""The API reference is generated from the docstrings (pdoc) and must stay buildable."""
import subprocess
import sys

import pytest

pytest.importorskip("pdoc")


def test_api_reference_builds(tmp_path):
    out = tmp_path / "api"
    r = subprocess.run([sys.executable, "-m", "pdoc", "roboadapt", "roboadapt.api", "roboadapt.symbolic",
                        "roboadapt.codegen", "roboadapt.runtime", "-o", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "Warn" not in r.stderr, r.stderr
    api = (out / "roboadapt" / "api.html").read_text()
    for name in ("load", "simulate", "jacobian", "base_parameters", "generate"):
        assert name in api
    assert (out / "roboadapt" / "symbolic" / "christoffel.html").exists()
    assert (out / "roboadapt" / "codegen" / "controller_c.html").exists()
