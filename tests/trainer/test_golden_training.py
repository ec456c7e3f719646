"""configs/thesis.json at seed 0 trains to the very log and policies recorded before the model
was described in vector shapes (tools/record_golden.py wrote tests/fixtures/golden).

The log depends on libtorch's BLAS (MKL), whose kernels differ between processor families:
the files were recorded on an x86_64 machine with AVX-512, and the test runs only on one."""

import hashlib
import json
import pathlib

import pytest

from test_train_cli import run

ROOT = pathlib.Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "tests" / "fixtures" / "golden"


def _has_avx512() -> bool:
    try:
        return "avx512f" in pathlib.Path("/proc/cpuinfo").read_text()
    except OSError:
        return False


@pytest.mark.skipif(not _has_avx512(), reason="golden training files were recorded with AVX-512 MKL kernels")
def test_thesis_config_trains_to_the_recorded_log_and_policies(train_exe, tmp_path):
    cfg = json.loads((ROOT / "configs" / "thesis.json").read_text())
    cfg.setdefault("output", {})["progress"] = False
    (tmp_path / "cfg.json").write_text(json.dumps(cfg))
    result = run(train_exe, "--config", tmp_path / "cfg.json", "--run-dir", tmp_path / "run")
    assert result.returncode == 0, result.stderr
    golden = json.loads((GOLDEN / "golden.json").read_text())["files"]
    log = (tmp_path / "run" / "log.jsonl").read_bytes()
    assert log == (GOLDEN / "thesis_log.jsonl").read_bytes()
    for name, digest in golden.items():
        assert hashlib.sha256((tmp_path / "run" / name).read_bytes()).hexdigest() == digest, name
