"""Every bad input of tests/bad_inputs.py fails cleanly.

* a command line: one line ``tvsmc: error: ...`` naming the field, exit status 2, nothing on
  stdout, nothing written;
* a Python call: a TypeError or ValueError whose message names the argument.

Before the fixes of issue 9, 61 of the 81 command lines gave such a line (argparse printed its
usage block, ``--out ''`` and ``--plot ''`` ran on, ``--e0 -1e6`` was "expected one argument").
Before the fixes of issue 18, 604 of the 681 cases of today's corpus were clean (``--out ''``
ran ``compare``/``codegen``/``tune``, ``tune --workers 0`` ran the study, raw ``[Errno ...]``
messages, ``design --bogus`` blamed ``--c``, strings accepted as numbers, ...).
"""

import pytest

import bad_inputs
from bad_inputs import BAD, D, clean, make_files, py_run, run

PY = bad_inputs._py_cases()


def test_the_corpus_holds_at_least_400_cases_across_every_command_and_the_api():
    commands = {argv[0] for _, argv, _ in BAD if argv and not argv[0].startswith("-")}
    assert commands >= {"design", "simulate", "reproduce", "scenarios", "compare", "sweep", "tune", "codegen"}
    assert len(BAD) + len(PY) >= 400 and len(PY) >= 100
    assert len({b[0] for b in BAD} | {p[0] for p in PY}) == len(BAD) + len(PY)  # ids are unique


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    d = tmp_path_factory.mktemp("bad")
    make_files(d)
    return d


@pytest.mark.parametrize("argv,needle", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_command_line_one_line_exit_2(scratch, argv, needle):
    rc, out, err = run(argv, scratch)
    assert clean(rc, err), (rc, err)
    assert needle.replace(D, str(scratch)) in err
    assert out == ""  # nothing half-done on stdout


@pytest.mark.parametrize("call,needle", [p[1:] for p in PY], ids=[p[0] for p in PY])
def test_bad_python_call_names_the_argument(call, needle):
    ok, msg = py_run(call)
    assert ok, msg
    assert needle in msg, msg


def test_bad_input_wrote_nothing(scratch):
    """No result folders or reports appeared in the scratch folder (the cwd of every run)."""
    made = {p.name for p in scratch.iterdir()} - set(bad_inputs.FILES)
    assert made <= {"r"} and not any((scratch / n).exists() for n in ("r", "c", "s", "t", "results")), made
