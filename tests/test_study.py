"""The study engine: executors, the resumable journal, failures recorded, the command line."""

import json
import textwrap
import time

import pytest

from lcpfric.cli import main as cli
from lcpfric.errors import InputError
from lcpfric.study import Study, case_id, load_study, run_study

CASES = [dict(x=x, label=f"c{x}") for x in range(1, 6)]
_CALLS = {"flaky": 0}


def square(case):  # module level: the processes executor pickles it
    return [dict(step=j, value=case["x"] ** 2 + j) for j in range(2)]


def fails_on_3(case):
    if case["x"] == 3:
        raise ValueError("three is bad")
    return dict(value=case["x"])


def interrupted_at_3(case):
    if case["x"] == 3:
        raise KeyboardInterrupt  # as from Ctrl-C: not a case failure, the run stops
    return dict(value=case["x"])


def flaky(case):
    if case["x"] == 2 and _CALLS["flaky"] == 0:
        _CALLS["flaky"] += 1
        raise RuntimeError("transient")
    return dict(value=case["x"])


def dies_on_3(case):
    if case["x"] == 3:
        import os

        os._exit(1)  # as a native solver's segfault would: the process is gone
    return dict(value=case["x"])


def sleeps(case):
    time.sleep(3 if case["x"] == 2 else 0)
    return dict(value=case["x"])


def test_serial_run_writes_a_tidy_table_and_report(tmp_path):
    res = run_study(Study("sq", CASES, square), tmp_path, progress=lambda s: None)
    df = res.table
    assert res.ran == 5 and res.skipped == 0 and not res.failed
    assert len(df) == 10 and set(df.status) == {"ok"}  # two rows per case
    assert {"case", "x", "label", "step", "value", "status", "error", "seconds"} <= set(df)
    for c in CASES:
        sel = df[df.case == case_id(c)]
        assert sorted(sel.value) == [c["x"] ** 2, c["x"] ** 2 + 1]
    assert res.csv.exists() and "5 cases ok, 0 failed" in res.report.read_text()


def test_a_failing_case_is_recorded_and_the_study_carries_on(tmp_path):
    res = run_study(Study("f", CASES, fails_on_3), tmp_path, progress=lambda s: None)
    df = res.table
    bad = df[df.status == "failed"]
    assert list(bad.x) == [3] and "ValueError: three is bad" in bad.error.iloc[0]
    assert sorted(df[df.status == "ok"].value) == [1, 2, 4, 5]
    assert len(res.failed) == 1 and "1 failed" in res.report.read_text()
    # a failed case is done unless asked again
    again = run_study(Study("f", CASES, fails_on_3), tmp_path, progress=lambda s: None)
    assert again.ran == 0 and again.skipped == 5


def test_an_interrupted_study_resumes_where_it_stopped(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        run_study(Study("r", CASES, interrupted_at_3), tmp_path, progress=lambda s: None)
    lines = (tmp_path / "r.jsonl").read_text().splitlines()
    assert [json.loads(r)["x"] for r in lines] == [1, 2]  # written as each case finished
    (tmp_path / "r.jsonl").open("a").write('{"case": "cut sh')  # a line cut short
    res = run_study(Study("r", CASES, fails_on_3), tmp_path, progress=lambda s: None)
    assert res.ran == 3 and res.skipped == 2  # only 3, 4, 5 run again
    assert sorted(res.table.x) == [1, 2, 3, 4, 5]


def test_rerun_failed_and_fresh(tmp_path):
    _CALLS["flaky"] = 0
    first = run_study(Study("fl", CASES, flaky), tmp_path, progress=lambda s: None)
    assert len(first.failed) == 1
    second = run_study(Study("fl", CASES, flaky), tmp_path, rerun_failed=True,
                       progress=lambda s: None)
    assert second.ran == 1 and not second.failed
    assert set(second.table.status) == {"ok"} and len(second.table) == 5
    third = run_study(Study("fl", CASES, flaky), tmp_path, fresh=True, progress=lambda s: None)
    assert third.ran == 5 and (tmp_path / "fl.jsonl.old").exists()


def test_report_only_runs_no_case_and_rebuilds_the_report(tmp_path):
    run_study(Study("ro", CASES[:3], square), tmp_path, progress=lambda s: None)
    (tmp_path / "ro.md").unlink()
    res = run_study(Study("ro", CASES, square), tmp_path, report_only=True,
                    progress=lambda s: None)
    assert res.ran == 0 and res.skipped == 5  # two cases not on record: not run
    assert sorted(set(res.table.x)) == [1, 2, 3]
    assert "3 cases ok, 0 failed" in res.report.read_text()
    with pytest.raises(InputError, match="no journal"):
        run_study(Study("none", CASES, square), tmp_path, report_only=True)
    with pytest.raises(InputError, match="report_only"):
        run_study(Study("ro", CASES, square), tmp_path, report_only=True, fresh=True)


def test_time_limit_records_the_case_as_failed(tmp_path):
    res = run_study(Study("t", CASES[:3], sleeps), tmp_path, time_limit=1,
                    progress=lambda s: None)
    bad = res.table[res.table.status == "failed"]
    assert list(bad.x) == [2] and bad.seconds.iloc[0] < 2.5  # stopped at the limit


def test_processes_executor_gives_the_serial_table(tmp_path):
    a = run_study(Study("p", CASES, square), tmp_path / "a", progress=lambda s: None)
    b = run_study(Study("p", CASES, square), tmp_path / "b", executor="processes",
                  workers=2, progress=lambda s: None)
    key = ["case", "step"]
    ta, tb = (t.sort_values(key).reset_index(drop=True) for t in (a.table, b.table))
    assert ta[["case", "step", "value"]].equals(tb[["case", "step", "value"]])


def test_a_case_that_kills_its_process_is_recorded(tmp_path):
    res = run_study(Study("k", CASES[:3], dies_on_3), tmp_path, executor="processes",
                    workers=1, progress=lambda s: None)
    df = res.table.sort_values("x")
    assert list(df.status) == ["ok", "ok", "failed"]
    assert "worker lost" in df.error.iloc[2]


STUDY_FILE = '''
from lcpfric.study import Study

def run(case):
    return dict(y=2 * case["x"])

STUDY = Study("twice", [dict(x=x) for x in range(4)], run)
'''


def test_a_study_on_file_runs_on_a_local_dask_cluster(tmp_path):
    pytest.importorskip("dask.distributed")
    (tmp_path / "twice.py").write_text(textwrap.dedent(STUDY_FILE))
    st = load_study("twice", str(tmp_path))
    res = run_study(st, tmp_path / "out", executor="dask", workers=1, progress=lambda s: None)
    assert sorted(res.table.y) == [0, 2, 4, 6] and set(res.table.status) == {"ok"}


def test_command_line(tmp_path, capsys):
    (tmp_path / "twice.py").write_text(textwrap.dedent(STUDY_FILE))
    assert cli(["study", "--list", "--dir", str(tmp_path)]) == 0
    assert "twice" in capsys.readouterr().out
    assert cli(["study", "twice", "--dir", str(tmp_path), "--out", str(tmp_path / "o")]) == 0
    assert "4 cases run" in capsys.readouterr().out
    assert (tmp_path / "o" / "twice.csv").exists()
    assert cli(["study", "twice", "--dir", str(tmp_path), "--out", str(tmp_path / "o"),
                "--report"]) == 0
    assert "0 cases run" in capsys.readouterr().out
    assert cli(["study", "nope", "--dir", str(tmp_path)]) == 2
    assert "not found" in capsys.readouterr().err
    assert cli(["study", "twice", "--dir", str(tmp_path), "--workers", "0"]) == 2


@pytest.mark.parametrize("kwargs, match", [
    (dict(executor="threads"), "executor"),
    (dict(workers=0), "workers"),
    (dict(scheduler="tcp://x:1"), "scheduler"),
    (dict(time_limit=0), "time_limit"),
    (dict(executor="dask", time_limit=5), "time_limit"),
])
def test_bad_arguments(tmp_path, kwargs, match):
    with pytest.raises(InputError, match=match):
        run_study(Study("b", CASES, square), tmp_path, **kwargs)


def test_bad_cases(tmp_path):
    with pytest.raises(InputError, match="twice"):
        run_study(Study("d", [dict(x=1), dict(x=1)], square), tmp_path)
    with pytest.raises(InputError, match="reserved"):
        run_study(Study("d", [dict(x=1, status="a")], square), tmp_path)
    res = run_study(Study("d", [dict(x=1)], lambda c: 42), tmp_path, progress=lambda s: None)
    assert "must return a dict" in res.table.error.iloc[0]  # a bad return is a failed case
    res = run_study(Study("e", [dict(x=1)], lambda c: dict(x=3)), tmp_path,
                    progress=lambda s: None)
    assert "the case's own" in res.table.error.iloc[0]


def test_progress_bar_and_what_each_case_ran_on(tmp_path):
    """Each finished case prints the bar with its count; every row records the versions and
    the processor (read back from the table, so a report rebuilt elsewhere keeps them)."""
    import numpy
    import pandas as pd

    from lcpfric.study import machines

    lines = []
    res = run_study(Study("sq", CASES, square), tmp_path, progress=lines.append)
    bars = [ln for ln in lines if ln.startswith("[")]
    assert [b.split("]")[1].split("/")[0].strip() for b in bars] == ["1", "2", "3", "4", "5"]
    assert bars[-1].startswith("[" + "#" * 20 + "]") and "left" not in bars[-1]
    df = res.table
    assert df.machine.nunique() == 1 and f"numpy {numpy.__version__}" in df.machine[0]
    assert machines(df) == f"Run with {df.machine[0]}." and machines(df) in \
        res.report.read_text()
    old = pd.DataFrame(dict(case=["a", "b"], machine=[None, "x 1"]))
    assert machines(old) == "Run with: not recorded (1 cases); x 1 (1 cases)."
