"""Bad inputs end in one clear error line: the corpus of tests/bad_inputs through the CLI, hypothesis
mutations of scenario files and result folders through their loaders, and the CLI's catch-all.

The corpus (tests/bad_inputs/make_corpus.py) runs each case's `swmr` command line in a child
process with limits (tests/bad_inputs/corpus_runner.py: 3 GB address space, 30 s CPU, 30 s
wall clock) and asserts: exit 1 or 2, the last line of stderr an ``Error:`` line that is not
an internal error, no traceback, nothing created outside the working directory, the inputs
unchanged, no half-written result folder, and nothing unpickled. The children are forked from
a process that imported swmr once (tests/bad_inputs/zygote.py), so a case costs ~0.1 s
instead of ~2 s of imports; the cases marked ``fresh`` also run through the installed ``swmr``
script in a new interpreter, and ``SWMR_CORPUS_FRESH=1`` runs them all that way.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import click
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).parent / "bad_inputs"))

import make_corpus
from corpus_runner import ADDRESS_SPACE, Outcome, Runner, judge

from swmr.cli import DEBUG_HINT, MAX_MESSAGE, main
from swmr.errors import ParameterError, SwmrError
from swmr.params import PAPER
from swmr.params_io import params_to_dict

CASES = make_corpus.cases()
FRESH_ALL = os.environ.get("SWMR_CORPUS_FRESH") == "1"


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    return make_corpus.make_base(tmp_path_factory.mktemp("corpus_base"))


@pytest.fixture(scope="module")
def runner():
    with Runner(fresh=FRESH_ALL) as r:
        yield r


def _check(case, outcome) -> None:
    verdict = judge(case, outcome)
    assert verdict.kind in ("clear", "ok"), (
        f"{verdict.kind}: {verdict.why}\n  command: swmr {' '.join(case.args)}  (owner {case.owner})\n"
        f"  exit {outcome.rc}, signal {outcome.signal}, {outcome.wall:.1f} s\n"
        f"  stderr (end): {outcome.stderr[-1500:]}\n  stdout (end): {outcome.stdout[-500:]}"
    )


def _skip_unsupported(case) -> None:
    if "fifo" in case.needs and not hasattr(os, "mkfifo"):
        pytest.skip("no FIFOs on this OS")


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_corpus_case(case, base, runner, tmp_path):
    """One bad input through the CLI in a limited child process: a clear one-line error (or, for
    the ok-* controls, success), and nothing written where it must not be."""
    _skip_unsupported(case)
    _check(case, runner.run_case(case, base, tmp_path))


FRESH = [c for c in CASES if c.fresh]


@pytest.mark.slow
@pytest.mark.skipif(FRESH_ALL, reason="every case already ran in a fresh interpreter")
@pytest.mark.parametrize("case", FRESH, ids=[c.id for c in FRESH])
def test_corpus_case_in_a_fresh_interpreter(case, base, tmp_path):
    """The dangerous cases (bombs, pickles, huge models, /dev/zero) also through the installed
    `swmr` script started afresh, so that the imports run under the limits too."""
    with Runner(fresh=True) as fresh:
        _check(case, fresh.run_case(case, base, tmp_path))


def test_corpus_covers_the_issue():
    """The corpus holds every kind of bad input the issue names, and valid controls."""
    ids = " ".join(c.id for c in CASES)
    for needle in ("pickle", "zip-bomb", "billion-laughs", "xxe", "nan", "bool", "str", "truncated",
                   "from-other-run", "non-utf8", "bom", "deep", "2MB", "dev-zero", "fifo", "directory",
                   "symlink", "1000-link", "dt-1e-300", "duration-1e300", "1e9-cells", "manifest-lies", "ok-"):
        assert needle in ids, needle
    assert len(CASES) >= 150


@pytest.mark.parametrize("rc, sig, timed_out, stderr, problems, kind", [
    (1, None, False, "Error: s.toml:2: dt_s = True must be a finite number\n", [], "clear"),
    (1, None, False, "Traceback (most recent call last):\n  ...\nKeyError: 'x'\n", [], "traceback"),
    (0, None, False, "", [], "silent"),
    (None, 9, True, "", [], "hang"),
    (None, 11, False, "", [], "crash"),
    (1, None, False, "Error: internal error: KeyError: 'x' (run with --debug for the traceback)\n", [], "internal"),
    (1, None, False, "Error: bad\nsome more\n", [], "unclear"),
    (3, None, False, "Error: bad\n", [], "unclear"),
    (1, None, False, "Error: bad\n", ["created /tmp/x"], "leak"),
])
def test_judge_tells_each_failure(rc, sig, timed_out, stderr, problems, kind):
    """The corpus' verdicts: each kind of failure is told apart from a clear error."""
    case = make_corpus.Case("x", [], lambda d, b: None, "CORPUS")
    assert judge(case, Outcome(rc, sig, timed_out, 1.0, 0, "", stderr, problems)).kind == kind


@pytest.mark.parametrize("args, names, last, kind", [
    (make_corpus.SIM, (), "Error: s.toml:2: dt_s = True must be a finite number", "clear"),
    (make_corpus.SIM, (), "Error: /tmp/a/b/s.toml: is not valid TOML", "clear"),
    (make_corpus.SIM, (), "Error: Invalid value for '[SCENARIO_FILE]': File 's.toml' is a directory.", "clear"),
    (make_corpus.SIM, (), "Error: dt_s = True must be a finite number", "unnamed"),
    (make_corpus.SIM, (), "Error: xs.toml: is not valid TOML", "unnamed"),
    (make_corpus.SIM, (), "Error: s.toml2: is not valid TOML", "unnamed"),
    (make_corpus.SIM, ("h.npz",), "Error: s.toml:55: terrain.file is not a valid heightmap", "unnamed"),
    (make_corpus.SIM, ("h.npz",), "Error: s.toml:55: 'h.npz' is bad: h.npz.x[1] = 19.0 must increase", "clear"),
    (make_corpus.WRENCH, ("state.npz",), "Error: cannot read a saved result in r: r/state.npz: t is bad", "clear"),
    (make_corpus.WRENCH, ("state.npz",), "Error: cannot read a saved result in r: r/robot.json: bad", "unnamed"),
    (make_corpus.VIEW, (), "Error: cannot read the result in r: r/manifest.json: is missing", "clear"),
    (make_corpus.VIEW, (), "Error: cannot read the result: manifest.json: is missing", "unnamed"),
    (make_corpus.SIM + ["--dt", "inf"], ("--dt", "dt"), "Error: dt = inf s is too large", "clear"),
    (make_corpus.SIM + ["--dt", "inf"], ("--dt", "dt"), "Error: inf is too large", "unnamed"),
    (["simulat"], (), "Error: No such command 'simulat'.", "clear"),
    (["simulat"], (), "Error: No such command.", "unnamed"),
])
def test_judge_needs_the_error_to_name_what_is_at_fault(args, names, last, kind):
    """A clear error names what is at fault: the case's input file or folder (a path ending in it,
    or for a result folder the file inside it that is wrong), or its option or command; an
    'Error:' line that names something else, or a longer or shorter name, is 'unnamed'."""
    case = make_corpus.Case("x", args, lambda d, b: None, "CORPUS", names=names)
    assert judge(case, Outcome(1, None, False, 1.0, 0, "", last + "\n", [])).kind == kind


def test_every_bad_case_names_what_is_at_fault():
    """Each bad case of the corpus has what its error must name: derived from its command line (its
    input, e.g. s.toml of `simulate s.toml --out out`), or given where the fault lies elsewhere (a
    heightmap, a file inside a result folder, an option); the controls have none."""
    derived = {c.id: make_corpus.input_argument(c.args) for c in CASES}
    assert derived["toml-bool-dt_s"] == "s.toml" and derived["toml-dev-zero-verify-sim"] == "/dev/zero"
    assert derived["res-wrench-empty-folder"] == "r" and derived["opt-unknown-command"] == "simulat"
    assert derived["toml-name-dash"] == "s.toml" and derived["opt-model-urdf-into-directory"] is None
    for c in CASES:
        assert bool(make_corpus.blame(c)) != c.expect_ok, c.id
    assert make_corpus.blame(next(c for c in CASES if c.id == "hm-npz-zip-bomb")) == ("h.npz",)
    assert make_corpus.blame(next(c for c in CASES if c.id == "res-view-state-nan-q")) == ("state.npz",)


@pytest.mark.slow
def test_zip_bomb_is_genuine(base):
    """The zip bomb inflates to the size its directory states (3.9 GB) and its CRC holds: the
    heightmap and state cases test a real bomb, not a broken zip. Read in 16 MB pieces."""
    import zipfile

    for kind, member in (("heightmap", "z.npy"), ("state", "q.npy")):
        with zipfile.ZipFile(base.bomb(kind)) as zf:
            info = zf.getinfo(member)
            assert info.file_size > 3.5e9
            n = 0
            with zf.open(member) as f:  # the CRC is checked at the end of the stream
                while chunk := f.read(1 << 24):
                    n += len(chunk)
            assert n == info.file_size


def test_reseal_keeps_a_folder_valid(base, tmp_path):
    """The corpus' reseal (for the cases about a file's content, not its hash) gives a folder that
    Result.load accepts when the content is valid, here with an added valid scenario.toml: the
    resealed cases then fail for their content, not for the manifest."""
    from swmr.result import Result

    r = tmp_path / "r"
    shutil.copytree(base.result, r)
    shutil.copyfile(Path(__file__).parents[1] / "scenarios" / "paper.toml", r / "scenario.toml")
    make_corpus.reseal(r)
    assert len(Result.load(r)) == len(Result.load(base.result))


# --- the CLI's catch-all (swmr/cli/__init__.py) --------------------------------------------------


def _break_model(monkeypatch, exc: BaseException) -> None:
    def boom(robot):
        raise exc

    monkeypatch.setattr("swmr.cli.model_cmd.model_summary", boom)


def _last_line(text: str) -> str:
    return [line for line in text.splitlines() if line.strip()][-1]


@pytest.mark.parametrize("exc, name", [(KeyError("boom"), "KeyError"), (MemoryError(), "MemoryError"),
                                       (RecursionError("maximum recursion depth exceeded"), "RecursionError"),
                                       (ZeroDivisionError("float division by zero"), "ZeroDivisionError")])
def test_internal_error_is_one_line(monkeypatch, exc, name):
    """An unexpected exception in any command: exit 1 and one line naming its type, with the hint
    to run with --debug; no traceback."""
    _break_model(monkeypatch, exc)
    res = CliRunner().invoke(main, ["model"])
    assert res.exit_code == 1 and isinstance(res.exception, SystemExit)
    assert "Traceback" not in res.output
    last = _last_line(res.stderr)
    assert last.startswith(f"Error: internal error: {name}") and last.endswith(f"({DEBUG_HINT})")
    assert len([line for line in res.stderr.splitlines() if line.strip()]) == 1


def test_debug_shows_the_traceback(monkeypatch):
    """`swmr --debug`: the traceback first, the same one-line error last."""
    _break_model(monkeypatch, KeyError("boom"))
    res = CliRunner().invoke(main, ["--debug", "model"])
    assert res.exit_code == 1
    assert "Traceback (most recent call last)" in res.stderr and "model_cmd.py" in res.stderr
    assert _last_line(res.stderr).startswith("Error: internal error: KeyError: 'boom'")


def test_swmr_error_is_its_message(monkeypatch):
    """A SwmrError that a command lets through is shown as its own message (not 'internal')."""
    _break_model(monkeypatch, ParameterError("base.mass", -1.0, "must be > 0 [kg]"))
    res = CliRunner().invoke(main, ["model"])
    assert res.exit_code == 1
    assert _last_line(res.stderr) == "Error: base.mass = -1.0 must be > 0 [kg]"


def test_long_and_multi_line_messages_become_one_bounded_line(monkeypatch):
    """A command's error with newlines and a 100 kB value is printed as one line of at most
    MAX_MESSAGE characters plus the note of what was cut."""
    _break_model(monkeypatch, click.ClickException("first\nsecond\n" + "x" * 100_000))
    res = CliRunner().invoke(main, ["model"])
    assert res.exit_code == 1
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("Error: first second xxx")
    assert len(lines[0]) < MAX_MESSAGE + 100


def test_keyboard_interrupt_is_left_to_click(monkeypatch):
    """Ctrl-C is not turned into an internal error: click's 'Aborted!' and exit 1."""
    _break_model(monkeypatch, KeyboardInterrupt())
    res = CliRunner().invoke(main, ["model"])
    assert res.exit_code == 1 and "Aborted!" in res.output and "internal error" not in res.output


def test_usage_errors_keep_exit_2():
    """click's own usage errors (a missing file) stay exit 2 with their Error: line last."""
    res = CliRunner().invoke(main, ["simulate", "no-such-file.toml"])
    assert res.exit_code == 2 and _last_line(res.stderr).startswith("Error: Invalid value")


# --- the URDF reader -----------------------------------------------------------------------------

_URDF_PROBE = """
import json, resource, sys
resource.setrlimit(resource.RLIMIT_AS, ({limit}, {limit}))
from swmr.model import model_from_urdf
out = {{}}
for name in ("billion_laughs.urdf", "xxe.urdf"):
    text = open(sys.argv[1] + "/" + name).read()
    try:
        model = model_from_urdf(text)
        out[name] = " ".join(list(model.names) + [f.name for f in model.frames])
    except Exception as err:
        out[name] = type(err).__name__ + ": " + str(err)
print(json.dumps(out))
"""


@pytest.mark.slow
def test_urdf_reader_expands_no_entities():
    """No command reads a user's URDF (swmr writes its own from the parameters), but the reader it
    uses, swmr.model.model_from_urdf (Pinocchio's urdfdom), expands neither the billion laughs
    (bounded memory and time) nor an external entity (no /etc/passwd content anywhere)."""
    proc = subprocess.run([sys.executable, "-c", _URDF_PROBE.format(limit=ADDRESS_SPACE), str(make_corpus.HERE)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert "lollol" not in out["billion_laughs.urdf"]
    passwd = Path("/etc/passwd").read_text().splitlines()[0] if Path("/etc/passwd").exists() else "root:x:0:0"
    assert passwd not in out["xxe.urdf"] and "root:" not in out["xxe.urdf"]


# --- hypothesis: scenario documents --------------------------------------------------------------

_SCENARIO = make_corpus.scenario_dict(make_corpus._drop_none(params_to_dict(PAPER)))
_VALID_TOML = make_corpus.to_toml(_SCENARIO)


def _paths(node, path=()):
    yield path
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, path + (i,))


_ALL_PATHS = [p for p in _paths(_SCENARIO) if p]
_scalars = st.one_of(st.booleans(), st.integers(min_value=-(2**70), max_value=2**70),
                     st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12))
_values = st.recursive(_scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(min_size=1, max_size=8), inner, max_size=3)), max_leaves=8)


def _get(doc, path):
    for k in path:
        doc = doc[k]
    return doc


def _load(text: bytes, folder: Path):
    from swmr.scenario_file import load_scenario

    path = folder / "h.toml"
    path.write_bytes(text)
    return load_scenario(path)


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    return tmp_path_factory.mktemp("hypothesis")


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(path=st.sampled_from(_ALL_PATHS), value=_values)
def test_scenario_loader_on_mutated_documents(scratch, path, value):
    """Any value at any depth of a valid scenario: load_scenario returns a Scenario or raises a
    SwmrError (never another exception); a bool or a string where a number was is always refused.
    Every example reaches the loader: _values draws only bool, int, float, str, list and dict, each of
    which make_corpus.to_toml writes (strings as JSON-escaped basic strings, so lone surrogates too)."""
    doc = make_corpus._set(_SCENARIO, path, value)
    old = _get(_SCENARIO, path)
    text = make_corpus.to_toml(doc).encode("utf-8")
    try:
        _load(text, scratch)
    except SwmrError:
        event("refused")
        return
    event("accepted")
    number = isinstance(old, (int, float)) and not isinstance(old, bool)
    assert not (number and isinstance(value, (bool, str))), f"{path} = {value!r} was accepted"


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_scenario_loader_on_mutated_bytes(scratch, data):
    """Random byte edits of a valid scenario file (cuts, insertions, replacements): a Scenario or a
    SwmrError, never another exception."""
    text = bytearray(_VALID_TOML.encode())
    for _ in range(data.draw(st.integers(1, 3))):
        at = data.draw(st.integers(0, len(text)))
        edit = data.draw(st.sampled_from(["cut", "insert", "replace"]))
        piece = data.draw(st.binary(min_size=1, max_size=8))
        if edit == "cut":
            del text[at:at + len(piece)]
        elif edit == "insert":
            text[at:at] = piece
        else:
            text[at:at + len(piece)] = piece
    try:
        _load(bytes(text), scratch)
    except SwmrError:
        pass


# --- hypothesis: result folders ------------------------------------------------------------------


@pytest.mark.slow
def test_no_byte_of_the_manifest_changes_unnoticed(base, tmp_path):
    """manifest.json cannot change by one byte and still load: each byte replaced by the next value,
    and each hex digit of manifest_sha256 by each of the 15 other hex digits, is refused with an error
    naming manifest.json. (All 255 values at every position, 271,320 loads, were tried once by hand.)"""
    from swmr.result import Result
    from swmr.result_files import SELF_HASH

    r = tmp_path / "r"
    shutil.copytree(base.result, r)
    raw = (r / "manifest.json").read_bytes()
    at = raw.index(f'"{SELF_HASH}": "'.encode()) + len(SELF_HASH) + 5  # its first hex digit
    assert set(raw[at:at + 64].decode()) <= set("0123456789abcdef") and raw[at + 64:at + 65] == b'"'
    edits = [(i, (raw[i] + 1) % 256) for i in range(len(raw))]
    edits += [(i, ord(h)) for i in range(at, at + 64) for h in "0123456789abcdef" if ord(h) != raw[i]]
    for i, value in edits:
        (r / "manifest.json").write_bytes(raw[:i] + bytes([value]) + raw[i + 1:])
        with pytest.raises(SwmrError) as refused:
            Result.load(r)
        assert make_corpus.names_in(str(refused.value), ("manifest.json",)), (i, value, str(refused.value))
    (r / "manifest.json").write_bytes(raw)
    assert len(Result.load(r)) == len(Result.load(base.result))  # the edits, not the copy, were refused


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_result_loader_on_mutated_folders(base, data):
    """Any change to a file of a valid result folder (a byte, a cut, an append, a deletion, a file
    from another run), the manifest included: Result.load raises a SwmrError naming that file, never
    another exception, never a load. The manifest's manifest_sha256 covers its every byte but the
    digest's own 64, and a change there breaks the digest: all 271,320 one-byte substitutions of a
    real manifest (each of its 1064 positions, each of 255 other values) were tried and refused."""
    from swmr.result import Result

    files = sorted(p.name for p in base.result.iterdir() if p.is_file())
    name = data.draw(st.sampled_from(files), label="file")
    how = data.draw(st.sampled_from(["byte", "cut", "append", "delete", "other-run"]), label="how")
    with tempfile.TemporaryDirectory() as tmp:
        r = Path(tmp) / "r"
        shutil.copytree(base.result, r)
        target = r / name
        raw = target.read_bytes()
        if how == "byte":
            at = data.draw(st.integers(0, len(raw) - 1), label="at")
            delta = data.draw(st.integers(1, 255), label="delta")
            target.write_bytes(raw[:at] + bytes([(raw[at] + delta) % 256]) + raw[at + 1:])
        elif how == "cut":
            target.write_bytes(raw[:data.draw(st.integers(0, len(raw) - 1), label="keep")])
        elif how == "append":
            target.write_bytes(raw + data.draw(st.binary(min_size=1, max_size=16), label="tail"))
        elif how == "delete":
            target.unlink()
        elif (base.other / name).exists() and (base.other / name).read_bytes() != raw:
            shutil.copyfile(base.other / name, target)
        else:
            target.unlink()
        with pytest.raises(SwmrError) as refused:
            Result.load(r)
    assert make_corpus.names_in(str(refused.value), (name,)), f"{how} of {name}: {refused.value}"
