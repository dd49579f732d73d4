"""Files and limits: certificates are never left half-written, concurrent writers do not
clobber each other, and oversized inputs are refused with exit 2 naming the limit.

The kill tests run a child Python whose file writes are slowed down (``os.fdopen`` wrapped
so that a write stops half-way and waits), so the parent can SIGKILL it mid-write
deterministically, without timing anything.
"""

from __future__ import annotations

import copy
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

import lmisafe
from lmisafe.checking.certificate import atomic_write_text, certificate_to_json, read_certificate
from lmisafe.cli.app import app
from lmisafe.errors import InputError
from lmisafe.methods.loading import problem_from_dict
from lmisafe.model.problem import LIMITS

ROOT = Path(__file__).resolve().parent.parent
runner = CliRunner()

GOOD = {
    "name": "t",
    "system": {"A": [[0.0, 1.0], [0.0, 0.0]], "B": [[0.0], [1.0]]},
    "initial": {"H": [[1, 0], [0, 1]], "h": 0.25},
    "safe": {"S": [[1, 0], [0, 1]], "s": 1.0},
}

# A child that runs `code` with every text write through os.fdopen stopping half-way: it
# writes the first half, flushes, prints HALF (and the temp file's name) and then waits
# until the file named by $GO exists (or forever, to be killed).
CHILD = r"""
import os, signal, sys, time
# SIGINT -> KeyboardInterrupt even when this test runs under a parent that ignores SIGINT
# (a background job of a non-interactive shell): Python keeps an inherited SIG_IGN
signal.signal(signal.SIGINT, signal.default_int_handler)
real_fdopen = os.fdopen

class Slow:
    def __init__(self, fh):
        self.fh = fh
    def __enter__(self):
        return self
    def __exit__(self, *exc):
        return self.fh.__exit__(*exc)
    def write(self, text):
        half = len(text) // 2
        self.fh.write(text[:half])
        self.fh.flush()
        print("HALF", flush=True)
        go = os.environ.get("GO")
        while not (go and os.path.exists(go)):
            time.sleep(0.01)
        return self.fh.write(text[half:])
    def __getattr__(self, name):
        return getattr(self.fh, name)

def slow_fdopen(fd, *a, **k):
    return Slow(real_fdopen(fd, *a, **k))

os.fdopen = slow_fdopen
"""


def _child(code: str, env_go: Path | None = None) -> subprocess.Popen:
    env = dict(os.environ)
    if env_go is not None:
        env["GO"] = str(env_go)
    return subprocess.Popen(
        [sys.executable, "-c", CHILD + code],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        cwd=ROOT,
    )


def _wait_half(proc: subprocess.Popen) -> None:
    assert proc.stdout is not None
    line = proc.stdout.readline()
    assert line.strip() == "HALF", (line, proc.stderr.read() if proc.stderr else "")


def _temps(directory: Path, name: str) -> list[Path]:
    return sorted(directory.glob(f".{name}.*.tmp"))


def test_sigkill_mid_write_leaves_old_file(tmp_path, example2_cert):
    """`lmisafe design --out` killed half-way through writing: the old certificate is intact."""
    target = tmp_path / "cert.json"
    old = certificate_to_json(example2_cert)
    target.write_text(old)
    code = (
        "from lmisafe.cli.app import main\n"
        f"main(['design', {str(ROOT / 'problems' / 'nominal.yaml')!r}, '--out', {str(target)!r},"
        " '--quiet'])\n"
    )
    proc = _child(code)
    try:
        _wait_half(proc)
        # mid-write: the half-written temp file exists, the target is still the old one
        (tmp,) = _temps(tmp_path, "cert.json")
        assert tmp.stat().st_size > 0
        assert target.read_text() == old
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert target.read_text() == old
    assert lmisafe.verify_certificate(read_certificate(target)).valid
    # A SIGKILLed process cannot clean up: its temp file stays, hidden (dot-name, .tmp) and
    # never read as a certificate; the next write is unaffected by it.
    stale = _temps(tmp_path, "cert.json")
    assert len(stale) == 1 and stale[0].name.startswith(".")
    r = runner.invoke(
        app, ["design", str(ROOT / "problems" / "nominal.yaml"), "--out", str(target), "--quiet"]
    )
    assert r.exit_code == 0, r.output
    assert read_certificate(target)["method"] == "corollary5"
    assert _temps(tmp_path, "cert.json") == stale


def test_sigkill_mid_write_of_new_file_leaves_no_file(tmp_path):
    target = tmp_path / "result.json"
    code = (
        "import json\n"
        "from lmisafe.checking.certificate import atomic_write_text\n"
        f"atomic_write_text({str(target)!r}, json.dumps({{'x': list(range(200_000))}}))\n"
    )
    proc = _child(code)
    try:
        _wait_half(proc)
        assert not target.exists()
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert not target.exists()


def test_interrupt_mid_write_removes_temp_file(tmp_path):
    """SIGINT (KeyboardInterrupt) mid-write: no target, and the temp file is cleaned up."""
    target = tmp_path / "result.json"
    code = (
        "from lmisafe.checking.certificate import atomic_write_text\n"
        f"atomic_write_text({str(target)!r}, 'x' * 100000)\n"
    )
    proc = _child(code)
    try:
        _wait_half(proc)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode != 0
    assert not target.exists()
    assert _temps(tmp_path, "result.json") == []


def test_concurrent_writers_do_not_clobber_temp_files(tmp_path):
    """Writer A stops half-way; writer B writes the same target completely meanwhile; then A
    finishes. Each rename installs a complete file of its own writer: B's, then A's."""
    target = tmp_path / "cert.json"
    go = tmp_path / "go"
    text_a = json.dumps({"writer": "A", "pad": "a" * 50_000})
    code = (
        "from lmisafe.checking.certificate import atomic_write_text\n"
        f"atomic_write_text({str(target)!r}, {text_a!r})\n"
    )
    proc = _child(code, env_go=go)
    try:
        _wait_half(proc)
        (tmp_a,) = _temps(tmp_path, "cert.json")
        text_b = json.dumps({"writer": "B", "pad": "b" * 70_000})
        atomic_write_text(target, text_b)  # B in this process, same directory and target
        assert target.read_text() == text_b
        assert _temps(tmp_path, "cert.json") == [tmp_a]  # B did not touch A's temp file
        go.touch()
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert target.read_text() == text_a
    assert _temps(tmp_path, "cert.json") == []


def test_many_concurrent_writers(tmp_path):
    """Four processes each writing one target 20 times: the result is always one complete
    text, and no temp file is left."""
    target = tmp_path / "r.json"
    code = (
        "import sys, json\n"
        "from lmisafe.checking.certificate import atomic_write_text\n"
        "w = sys.argv[1]\n"
        f"t = {str(target)!r}\n"
        "for i in range(20):\n"
        "    atomic_write_text(t, json.dumps({'w': w, 'i': i, 'pad': w * 20000}))\n"
    )
    procs = [
        subprocess.Popen([sys.executable, "-c", code, w], cwd=ROOT, stderr=subprocess.PIPE)
        for w in "abcd"
    ]
    for p in procs:
        _, err = p.communicate(timeout=60)
        assert p.returncode == 0, err
    data = json.loads(target.read_text())
    assert data["i"] == 19 and data["pad"] == data["w"] * 20000
    assert list(tmp_path.iterdir()) == [target]


# --------------------------------------------------------------------------- limits


def _refused(tmp_path: Path, content: str | bytes, needle: str) -> None:
    f = tmp_path / "big.yaml"
    if isinstance(content, bytes):
        f.write_bytes(content)
    else:
        f.write_text(content)
    with pytest.raises(InputError) as ei:
        lmisafe.load_problem(f)
    assert needle in str(ei.value)
    r = runner.invoke(app, ["design", str(f), "--out", str(tmp_path / "c.json")])
    assert r.exit_code == 2, r.output
    assert needle in r.output and "Traceback" not in r.output
    assert not (tmp_path / "c.json").exists()


def test_oversized_file_refused_before_parsing(tmp_path, monkeypatch):
    f = tmp_path / "big.yaml"
    with f.open("wb") as fh:  # sparse: 10 MB + 1 byte without writing them
        fh.truncate(LIMITS["file_bytes"] + 1)

    def no_parse(*a, **k):
        raise AssertionError("the oversized file was parsed")

    monkeypatch.setattr(yaml, "safe_load", no_parse)
    with pytest.raises(InputError) as ei:
        lmisafe.load_problem(f)
    assert str(LIMITS["file_bytes"]) in str(ei.value) and "limit" in str(ei.value)
    r = runner.invoke(app, ["design", str(f)])
    assert r.exit_code == 2 and str(LIMITS["file_bytes"]) in r.output


def test_file_at_the_size_limit_is_read(tmp_path):
    text = yaml.safe_dump(GOOD)
    pad = LIMITS["file_bytes"] - len(text.encode())
    f = tmp_path / "p.yaml"
    f.write_text(text + "#" * (pad - 1) + "\n")
    assert f.stat().st_size == LIMITS["file_bytes"]
    assert lmisafe.load_problem(f).n_x == 2


def test_too_many_vertices(tmp_path):
    d = copy.deepcopy(GOOD)
    v = {"A": [[0.0, 1.0], [0.0, 0.0]], "B": [[0.0], [1.0]]}
    d["system"] = {"vertices": [v] * (LIMITS["vertices"] + 1)}
    _refused(tmp_path, yaml.safe_dump(d), f"at most {LIMITS['vertices']} vertices")
    d["system"] = {"vertices": [v] * LIMITS["vertices"]}
    p = problem_from_dict(d)
    assert len(p.A) == LIMITS["vertices"]


def _identity(n: int) -> list[list[float]]:
    return [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]


def test_too_many_states(tmp_path):
    n = LIMITS["states"] + 1
    d = {
        "system": {"A": _identity(n), "B": [[1.0]] * n},
        "initial": {"H": _identity(n), "h": 0.1},
        "safe": {"S": _identity(n), "s": 1.0},
    }
    _refused(tmp_path, json.dumps(d), f"at most {LIMITS['states']} states")


def test_too_many_inputs(tmp_path):
    d = copy.deepcopy(GOOD)
    d["system"]["B"] = [[1.0] * (LIMITS["inputs"] + 1)] * 2
    _refused(tmp_path, yaml.safe_dump(d), f"at most {LIMITS['inputs']} inputs")


def test_nesting_too_deep(tmp_path):
    deep = "[" * (LIMITS["nesting"] + 5) + "1" + "]" * (LIMITS["nesting"] + 5)
    _refused(tmp_path, yaml.safe_dump(GOOD) + f"description: {deep}\n", "nesting")
    very_deep = "[" * 100_000 + "]" * 100_000  # deeper than the YAML parser's own limit
    _refused(tmp_path, f"description: {very_deep}\n", "nest")
    _refused(tmp_path, yaml.safe_dump(GOOD) + "description: &a [*a]\n", "nesting")  # a cycle


def test_yaml_alias_bomb_refused(tmp_path):
    """A 700-byte file whose aliases expand to 10^9 values ("billion laughs"): refused by the
    total-values limit instead of walking every value (it used to hang)."""
    lines = ["a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    for i in range(1, 9):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]")
    text = "x:\n" + "".join(f"  {x}\n" for x in lines) + yaml.safe_dump(GOOD)
    text += "description: *a8\n"
    assert len(text) < 1000
    _refused(tmp_path, text, f"at most {LIMITS['values']} values")


def test_yaml_aliases_for_shared_matrices_still_work(tmp_path):
    text = (
        "system:\n  vertices:\n"
        "    - {A: [[0, 1], [0, 0]], B: &b [[0], [1]]}\n"
        "    - {A: [[0, 1], [0.1, 0]], B: *b}\n"
        "initial: {H: &eye [[1, 0], [0, 1]], h: 0.25}\n"
        "safe: {S: *eye, s: 1}\n"
    )
    f = tmp_path / "alias.yaml"
    f.write_text(text)
    p = lmisafe.load_problem(f)
    assert p.N == 2 and (p.B[0] == p.B[1]).all()


def test_oversized_certificate_refused(tmp_path):
    f = tmp_path / "big.json"
    with f.open("wb") as fh:
        fh.truncate(64 * 1024 * 1024 + 1)
    r = runner.invoke(app, ["verify", str(f)])
    assert r.exit_code == 2 and "64 MiB" in r.output


def test_large_valid_problem_loads(tmp_path):
    """About a megabyte of numbers at the state and input limits loads (with libyaml's safe
    loader this takes about a second; pure-Python PyYAML needed minutes for 10 MB)."""
    import numpy as np

    n, nu, N = LIMITS["states"], LIMITS["inputs"], 8
    rng = np.random.default_rng(0)
    d = {
        "system": {
            "vertices": [
                {
                    "A": rng.standard_normal((n, n)).tolist(),
                    "B": rng.standard_normal((n, nu)).tolist(),
                }
                for _ in range(N)
            ]
        },
        "initial": {"H": _identity(n), "h": 0.1},
        "safe": {"S": _identity(n), "s": 1.0},
    }
    f = tmp_path / "large.yaml"
    f.write_text(json.dumps(d))  # JSON is YAML
    assert f.stat().st_size > 700_000
    p = lmisafe.load_problem(f)
    assert (p.n_x, p.n_u, p.N) == (n, nu, N)
    np.testing.assert_array_equal(p.A[3], np.array(d["system"]["vertices"][3]["A"]))


def test_written_files_have_the_usual_permissions(tmp_path):
    """mkstemp creates 0600; a certificate is for sharing: 0666 less the umask."""
    import os

    from lmisafe.checking.certificate import atomic_write_text

    f = tmp_path / "c.json"
    atomic_write_text(f, "{}\n")
    mask = os.umask(0o022)
    os.umask(mask)
    assert (f.stat().st_mode & 0o777) == (0o666 & ~mask)
    assert f.read_text() == "{}\n"
