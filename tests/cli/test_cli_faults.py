"""Fault injection over the whole command tree (issue #10): every user error is one ``error:`` line.

The cases are generated from the click tree that :func:`aquarom.cli.main` runs
(:func:`aquarom.cli.command`, groups recursed, hidden deprecated aliases skipped), not from a hand list:

* (a) ``nan``, ``inf`` and ``-inf`` for every numeric option and argument of every command;
* (b) for every output option (those built with :func:`aquarom.console.output_option`): a directory that
  cannot be written (``/proc``), a file used as a parent directory, a missing parent
  (``/nonexistent/sub/...``), an existing directory where a file is expected (or a file where a
  directory is expected), and an unsupported extension;
* (a') ``1.5`` for every integer option;
* (c) a few usage errors (a non-number, a non-integer, a missing argument, an unknown option or command).

Each case asserts: exit status 2, stderr exactly one non-empty line starting with ``error:`` that names
the option, no traceback, nothing created or changed in the working directory, ``/nonexistent`` not created.

The first case of each class runs as its own ``python -m aquarom.cli`` process; all cases then run
through :func:`aquarom.cli.main` in one driver subprocess (one interpreter: the suite stays fast).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

import aquarom
from aquarom.cli import _numeric_kind, command

SRC = str(Path(aquarom.__file__).resolve().parents[1])

#: values for required parameters that the generic filler cannot guess (command path, parameter name)
REQUIRED: dict[tuple[str, str], list[str]] = {
    ("swimmer sweep", "vary"): ["--vary", "period=1:2:2"],
    ("quadruped sweep", "vary"): ["--vary", "stride=0.05,0.08"],
}

#: commands that cannot be exercised here, with the reason (none so far: every command is covered)
SKIPPED: dict[str, str] = {}


def _commands() -> list[tuple[str, Any]]:
    found: list[tuple[str, Any]] = []

    def walk(cmd: Any, path: list[str]) -> None:
        subs = getattr(cmd, "commands", None)
        if subs:
            for name, sub in subs.items():
                if getattr(sub, "hidden", False):  # deprecated aliases (swim, leg, seabed, ...)
                    continue
                walk(sub, [*path, name])
        else:
            found.append((" ".join(path), cmd))

    walk(command(), [])
    return found


def _flag(param: Any) -> str | None:
    opts = [o for o in param.opts if o.startswith("--")]
    return max(opts, key=len) if opts else None


def _output_info(param: Any) -> dict[str, Any] | None:
    return getattr(param.callback, "aquarom_output", None) if param.callback else None


def _suffixes(info: dict[str, Any]) -> tuple[str, ...] | None:
    s = info["suffixes"]
    return None if s is None else tuple(s() if callable(s) else s)


def _good_output(info: dict[str, Any]) -> str:
    sfx = _suffixes(info)
    return "good-output" + (sfx[0] if sfx else ".out") if info["kind"] == "file" else "good-output-dir"


def _value(path: str, param: Any) -> list[str]:
    """A valid value for a parameter (to fill required ones): it must pass parsing, nothing more."""
    if (path, param.name) in REQUIRED:
        return REQUIRED[(path, param.name)]
    info = _output_info(param)
    ann = param.type_descriptor.annotation
    text = str(ann)
    if info is not None:
        v = _good_output(info)
    elif "Path" in text:
        v = "input.csv"  # an existing file of the fixture directory
    elif _numeric_kind(param) is not None:
        v = "1"
    else:
        v = "x"
    flag = _flag(param)
    n = max(1, param.nargs)
    return ([flag] if flag else []) + [v] * n


def _argv(path: str, cmd: Any, fault: Any, fault_values: list[str]) -> list[str]:
    """path + the faulty parameter first + every other required parameter filled in (arguments in order)."""
    opts: list[str] = []
    args: list[str] = []
    flag = _flag(fault)
    if flag:
        opts += [flag, *fault_values]
    for p in cmd.params:
        if p is fault:
            if not flag:
                args += fault_values
            continue
        if not p.required:
            continue
        vals = _value(path, p)
        if _flag(p):
            opts += vals
        else:
            args += vals
    # a positional value that looks like an option ('-inf') needs '--' before it, as on a shell
    sep = ["--"] if any(a.startswith("-") for a in args) else []
    return [*path.split(), *opts, *sep, *args]


def _cases() -> list[dict[str, Any]]:
    cases: list[dict[str, Any]] = []
    for path, cmd in _commands():
        if path in SKIPPED:
            continue
        for p in cmd.params:
            name = _flag(p) or p.name.upper()
            kind = _numeric_kind(p)
            n = max(1, p.nargs)
            if kind is not None:
                for bad in ("nan", "inf", "-inf"):
                    vals = [bad] + ["1"] * (n - 1)
                    cases.append(
                        {
                            "cls": "nonfinite",
                            "cmd": path,
                            "id": f"{path} {name} {bad}",
                            "argv": _argv(path, cmd, p, vals),
                            "name": name,
                        }
                    )
            if kind is int:
                cases.append(
                    {
                        "cls": "nonint",
                        "cmd": path,
                        "id": f"{path} {name} 1.5",
                        "argv": _argv(path, cmd, p, ["1.5"] * n),
                        "name": name,
                    }
                )
            info = _output_info(p)
            if info is not None:
                sfx = _suffixes(info)
                s = sfx[0] if sfx else ".out"
                if info["kind"] == "file":
                    file_sfx = [x for x in (sfx or (".out",)) if x not in info["directory_suffixes"]] or [".out"]
                    where = {
                        "proc": f"/proc/aquarom-fault{s}",
                        "sys": f"/sys/aquarom-fault{s}",
                        "file-as-parent": f"existing_file/x{s}",
                        "missing-parent": f"/nonexistent/sub/x{s}",
                        "existing-dir": f"existing_dir{file_sfx[0]}",
                    }
                else:
                    where = {
                        "proc": "/proc/aquarom-fault",
                        "sys": "/sys/aquarom-fault",
                        "file-as-parent": "existing_file/sub",
                        "missing-parent": "/nonexistent/sub/dir",
                        "existing-file": "existing_file",
                    }
                if sfx:
                    where["bad-extension"] = "out.unsupported-ext"
                if info["template"]:
                    where["bad-template"] = "out-{nosuchkey}" + s
                for what, v in where.items():
                    cases.append(
                        {
                            "cls": "output",
                            "cmd": path,
                            "id": f"{path} {name} {what}",
                            "argv": _argv(path, cmd, p, [v]),
                            "name": name,
                        }
                    )
    usage = [
        (["aqua", "simulate", "--command", "abc"], "--command"),
        (["aqua", "simulate", "--substeps", "1.5"], "--substeps"),
        (["aqua", "simulate", "--substeps", "nan"], "--substeps"),
        (["aqua", "fit"], "LOGS"),
        (["aqua", "simulate", "--no-such-option"], "--no-such-option"),
        (["aqua", "no-such-command"], "no-such-command"),
        (["swimmer", "trial", "tell", "--store", "input.csv", "abc"], "VALUE"),
        (["quadruped", "leg", "ik", "--x", "0.1"], "--y"),
        (["aqua", "simulate", "--command"], "--command"),
        (["aqua", "simulate", "--axis", "heave"], "--axis"),
        (["aqua", "synth", "--out", "x.csv", "--pattern", "bogus"], "--pattern"),
        (["quadruped", "seabed", "penetration", "--friction", "bogus"], "--friction"),
        (["quadruped", "seabed", "penetration", "--solver", "bogus"], "--solver"),
        (["quadruped", "leg", "fk", "--q1-deg", "10", "--q2-deg", "20"], "--q1-deg"),
        (["quadruped", "seabed", "penetration", "--dt", "-1"], "--dt"),  # a typer range (min=0)
        (["quadruped", "actuator", "size", "--max-stages", "0"], "--max-stages"),
        # numbers inside text options: refused as well
        (["aqua", "characterize", "--commands", "25,nan"], "--commands"),
        (["aqua", "synth", "--out", "x.csv", "--level", "inf"], "--level"),
        (["aqua", "fit", "input.csv", "--bound", "k1=nan:1"], "--bound"),
        (["aqua", "simulate", "--set", "k1=nan"], "k1"),
        (["swimmer", "simulate", "--set", "period=inf"], "period"),
        (["swimmer", "sweep", "--vary", "period=nan:2:3", "--out", "a.nc"], "--vary"),
        (["swimmer", "trial", "new", "--store", "a.db", "--param", "period=nan:2"], "--param"),
    ]
    for argv, name in usage:
        cases.append({"cls": "usage", "cmd": "", "id": "usage: " + " ".join(argv), "argv": argv, "name": name})
    return cases


CASES = _cases()

# run in one interpreter: main() per case, stdout/stderr captured, the working directory snapshot per case
DRIVER = r"""
import contextlib, io, json, os, signal, sys, traceback
from aquarom.cli import main

def too_long(signum, frame):  # a fault that slipped through starts computing: stop it, report it
    raise TimeoutError("the command ran past 30 s instead of failing at once")

signal.signal(signal.SIGALRM, too_long)

def snap():
    out = {}
    for root, dirs, files in os.walk("."):
        for n in dirs + files:
            p = os.path.join(root, n)
            st = os.lstat(p)
            out[p] = (st.st_size, st.st_mtime_ns, st.st_mode)
    return out

cases = json.load(open(sys.argv[1]))
results = []
for c in cases:
    before = snap()
    o, e = io.StringIO(), io.StringIO()
    exc = None
    with contextlib.redirect_stdout(o), contextlib.redirect_stderr(e):
        signal.alarm(30)
        try:
            code = main(c["argv"])
        except BaseException:
            code, exc = None, traceback.format_exc()
        finally:
            signal.alarm(0)
    after = snap()
    changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
    results.append({"code": code, "out": o.getvalue(), "err": e.getvalue(), "exc": exc, "changed": changed})
json.dump(results, open(sys.argv[2], "w"))
"""


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["COLUMNS"] = "100"
    env.pop("FORCE_COLOR", None)
    env["NO_COLOR"] = "1"
    return env


def _workdir(tmp: Path) -> Path:
    wd = tmp / "cwd"
    wd.mkdir()
    (wd / "existing_file").write_text("a file, not a directory\n")
    for s in (".csv", ".nc", ".json", ".png", ".gif", ".xml", ".out", ".parquet"):
        (wd / f"existing_dir{s}").mkdir()
    (wd / "input.csv").write_text("time_s,command_pct,angle_deg\n0,0,0\n")
    return wd


def _snapshot(wd: Path) -> dict[str, tuple[int, int, int]]:
    return {
        str(p.relative_to(wd)): (p.lstat().st_size, p.lstat().st_mtime_ns, p.lstat().st_mode) for p in wd.rglob("*")
    }


def _check(case: dict[str, Any], code: Any, err: str, exc: str | None, changed: list[str]) -> list[str]:
    problems = []
    if exc:
        problems.append(f"raised:\n{exc}")
    if code != 2:
        problems.append(f"exit {code}, expected 2")
    lines = [ln for ln in err.strip().splitlines()]
    if len(lines) != 1 or not lines[0].startswith("error:"):
        problems.append(f"stderr is not one 'error:' line: {err!r}")
    elif case["name"] not in lines[0]:
        problems.append(f"the error line does not name {case['name']}: {lines[0]!r}")
    if "Traceback" in err:
        problems.append("traceback on stderr")
    if changed:
        problems.append(f"changed in the working directory: {changed}")
    return problems


@pytest.fixture(scope="module")
def driver_results(tmp_path_factory) -> dict[str, dict[str, Any]]:
    assert not Path("/nonexistent").exists(), (
        "/nonexistent exists before the run: remove it (a fault case needs it missing)"
    )
    tmp = tmp_path_factory.mktemp("faults")
    wd = _workdir(tmp)
    (tmp / "cases.json").write_text(json.dumps(CASES))
    proc = subprocess.run(
        [sys.executable, "-c", DRIVER, str(tmp / "cases.json"), str(tmp / "results.json")],
        cwd=wd,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    results = json.loads((tmp / "results.json").read_text())
    assert not Path("/nonexistent").exists()
    return {c["id"]: r for c, r in zip(CASES, results)}


def test_the_generated_cases_cover_the_tree() -> None:
    """Every class has cases, every visible command is covered or listed as skipped, ids are unique."""
    by_cls: dict[str, int] = {}
    for c in CASES:
        by_cls[c["cls"]] = by_cls.get(c["cls"], 0) + 1
    assert by_cls.get("nonfinite", 0) >= 100 and by_cls.get("output", 0) >= 60 and by_cls.get("usage", 0) >= 5
    assert len({c["id"] for c in CASES}) == len(CASES)
    covered = {c["argv"][0] for c in CASES}
    assert {"aqua", "swimmer", "quadruped", "reproduce"} <= covered
    numeric_or_output = {p for p, cmd in _commands() if any(_numeric_kind(x) or _output_info(x) for x in cmd.params)}
    exercised = {c["cmd"] for c in CASES}
    assert numeric_or_output - set(SKIPPED) <= exercised, numeric_or_output - exercised
    assert len(numeric_or_output) >= 20
    print(f"\n{len(CASES)} fault cases: {by_cls}")


def test_every_output_option_uses_the_policy() -> None:
    """Options that name a file the command writes are built with output_option (so checked up front)."""
    writes = {"--out", "--plot", "--animate", "--video", "--envelope", "--save-xml", "--journal"}
    inputs = {("quadruped actuator size", "--requirements")}
    missing = []
    for path, cmd in _commands():
        for p in cmd.params:
            f = _flag(p)
            if f in writes and (path, f) not in inputs and _output_info(p) is None:
                missing.append(f"{path} {f}")
    assert not missing, f"output options without the output-path policy: {missing}"
    assert _output_info(next(p for p in dict(_commands())["swimmer trial new"].params if p.name == "store"))


@pytest.mark.parametrize("cls", ["nonfinite", "nonint", "output", "usage"])
def test_one_real_subprocess_per_class(tmp_path: Path, cls: str) -> None:
    """The first case of each class through ``python -m aquarom.cli`` (a real process, a real exit status)."""
    case = next(c for c in CASES if c["cls"] == cls)
    wd = _workdir(tmp_path)
    before = _snapshot(wd)
    proc = subprocess.run(
        [sys.executable, "-m", "aquarom.cli", *case["argv"]],
        cwd=wd,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=120,
    )
    after = _snapshot(wd)
    changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
    problems = _check(case, proc.returncode, proc.stderr, None, changed)
    assert not problems, f"{case['id']}: " + "; ".join(problems)
    assert proc.stdout == ""
    assert not Path("/nonexistent").exists()


@pytest.mark.parametrize("case", CASES, ids=[c["id"] for c in CASES])
def test_fault(driver_results: dict[str, dict[str, Any]], case: dict[str, Any]) -> None:
    r = driver_results[case["id"]]
    problems = _check(case, r["code"], r["err"], r["exc"], r["changed"])
    assert not problems, f"{' '.join(case['argv'])}: " + "; ".join(problems)
