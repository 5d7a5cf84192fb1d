"""Studies: an edited scenario, mixed-type axes, variant keys, the manifest, interrupts.

Every closed-loop run here is the two-link arm over 0.2-0.4 s, so the file stays fast.
"""

from __future__ import annotations

import json

import pandas as pd
import pytest

from rasmc.cli import main
from rasmc.exceptions import SimulationInterrupted, StudyError
from rasmc.scenario import load_scenario
from rasmc.study import load_study, plan_study, read_table, resolve_scenario, run_study
from rasmc.study import runner as study_runner
from rasmc.study.report import write_report
from rasmc.study.schema import study_from_dict

try:
    import tomllib
except ImportError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

SHORT = {"simulation.duration": 0.2, "outputs.figures": False}


def write_toml(path, data: dict):
    import tomli_w

    path.write_bytes(tomli_w.dumps(data).encode())
    return path


def scenario_file(path, duration: float):
    """Example 1 written out as a file of its own, with this duration."""
    data = load_scenario("paper_example1").to_dict()
    data["simulation"]["duration"] = duration
    data["outputs"]["figures"] = False
    return write_toml(path, data)


# ------------------------------------------------------- 1. an edited scenario file
def test_a_study_after_the_scenario_file_was_edited_uses_the_new_file(tmp_path):
    path = scenario_file(tmp_path / "sc.toml", 0.2)
    study = {
        "study": {"scenario": str(path)},
        "axis": [{"key": "controller.c", "values": [2.0]}],
    }
    first = run_study(study_from_dict(study), tmp_path / "a", workers=1).table
    assert first["t_end_s"][0] == pytest.approx(0.2)
    scenario_file(path, 0.4)  # the same file name, the same [study.set]: a new content
    outcome = run_study(study_from_dict(study), tmp_path / "b", workers=1)
    assert "duration = 0.4" in outcome.plan.scenario_toml  # what the plan describes
    assert outcome.table["t_end_s"][0] == pytest.approx(0.4)  # ... is what ran


def test_runs_use_the_planned_scenario_even_if_the_file_changes_after_planning(tmp_path):
    path = scenario_file(tmp_path / "sc.toml", 0.2)
    study = {"study": {"scenario": str(path)}, "axis": [{"key": "controller.c", "values": [3.0]}]}
    plan = plan_study(study_from_dict(study))
    scenario_file(path, 0.4)  # edited between planning and the run
    row = study_runner.run_one(plan.runs[0])
    assert row["status"] == "ok" and row["t_end_s"] == pytest.approx(0.2)


# ----------------------------------------------------------- 2. mixed-type axes
def test_an_axis_mixing_numbers_lists_and_text_writes_its_table(tmp_path):
    values = [0.5, [0.2, 0.5], "x", -1.0]
    study = {
        "study": {"scenario": "paper_example1", "set": SHORT},
        "axis": [
            {"key": "controller.phi", "values": values},
            {"key": "controller.c", "values": [2.0, 3]},  # numbers only: stays numeric
        ],
    }
    out = tmp_path / "out"
    outcome = run_study(study_from_dict(study), out, workers=1)
    assert (out / "table.parquet").is_file()
    t = read_table(out / "table.parquet")
    assert len(t) == 8
    # One type for the whole column: JSON text of each value, read back to the value.
    assert [json.loads(x) for x in t["controller.phi"]] == [v for v in values for _ in (0, 1)]
    assert pd.api.types.is_numeric_dtype(t["controller.c"])
    assert list(t["controller.c"]) == [2.0, 3.0] * 4
    status = dict(zip(t["run"], t["status"], strict=True))
    assert [status[i] for i in (0, 1, 2, 3)] == ["ok"] * 4  # 0.5 and [0.2, 0.5]
    assert [status[i] for i in (4, 5, 6, 7)] == ["failed"] * 4  # "x" and -1.0 are refused
    assert all(e.startswith("controller.phi") for e in t["error"][4:])
    assert outcome.failed == 4


def test_parts_written_with_per_cell_types_still_consolidate(tmp_path):
    # Parts of an older run of the study: a number in one, JSON text of a list in another.
    study = {
        "study": {"scenario": "paper_example1", "set": SHORT},
        "axis": [{"key": "controller.phi", "values": [0.5, [0.2, 0.5]]}],
    }
    spec = study_from_dict(study)
    out = tmp_path / "out"
    run_study(spec, out, workers=1)
    for i, cell in ((0, 0.5), (1, "[0.2, 0.5]")):  # as the per-cell rule wrote them
        part = out / "parts" / f"run_{i:06d}.parquet"
        frame = pd.read_parquet(part)
        frame["controller.phi"] = pd.Series([cell], dtype=object)
        frame.to_parquet(part, index=False)
    (out / "table.parquet").unlink()
    outcome = run_study(spec, out, workers=1)  # a resume with nothing left to run
    assert outcome.executed == []
    t = read_table(out / "table.parquet")
    assert [json.loads(x) for x in t["controller.phi"]] == [0.5, [0.2, 0.5]]


# ------------------------------------------------------ 3. keys of a variant's set
def test_a_variant_set_key_unknown_to_the_scenario_is_refused_before_any_run(tmp_path):
    study = {
        "study": {"scenario": "paper_example1", "set": SHORT, "controllers": ["rasmc", "stiff"]},
        "controllers": {"stiff": {"kind": "rasmc", "set": {"controller.cc": 5.0}}},
        "axis": [{"key": "controller.c", "values": [2.0]}],
    }
    with pytest.raises(StudyError) as info:
        run_study(study_from_dict(study), tmp_path / "out", workers=1)
    text = str(info.value)
    assert text.startswith("controllers.stiff.set"), text
    assert "controller.cc" in text and "did you mean 'c'" in text, text
    assert not (tmp_path / "out").exists()
    # A key of the variant's own controller: checked on the controller that kind builds.
    study["controllers"]["stiff"] = {"kind": "computed_torque", "set": {"controller.phi": 0.1}}
    with pytest.raises(StudyError, match=r"^controllers.stiff.set: controller.phi: unknown"):
        plan_study(study_from_dict(study))
    study["controllers"]["stiff"]["set"] = {"controller.kp": 50.0}
    plan = plan_study(study_from_dict(study))
    assert [r.controller for r in plan.runs] == ["rasmc", "stiff"]
    study["controllers"]["stiff"] = {"kind": "rasmc", "set": {"controller.c": 5.0}}
    plan = plan_study(study_from_dict(study))
    assert resolve_scenario(plan.runs[1]).controller["c"] == 5.0


# --------------------------------------------- 4. the manifest follows the study file
def test_an_edited_tolerance_reaches_study_json_and_the_report(tmp_path):
    study = {
        "study": {"name": "tol", "scenario": "paper_example1", "set": SHORT, "tolerance": 10.0},
        "axis": [{"key": "controller.c", "values": [2.0, 3.0]}],
    }
    path = write_toml(tmp_path / "s.toml", study)
    out = tmp_path / "out"
    run_study(path, out, workers=1, limit=1)
    study["study"]["tolerance"] = 1e-9  # no run is within this
    study["study"]["description"] = "edited"
    write_toml(path, study)
    outcome = run_study(path, out, workers=1)  # resumed: same fingerprint
    assert outcome.executed == [1]
    manifest = json.loads((out / "study.json").read_text())
    assert manifest["tolerance"] == 1e-9 and manifest["description"] == "edited"
    write_report(out / "table.parquet")
    s = pd.read_csv(out / "report" / "summary.csv", index_col=0)
    assert s.loc["scenario", "within"] == 0.0  # with 10.0 it would be 1.0
    # Another study is still refused there, and the manifest is left as it was.
    study["axis"][0]["values"] = [2.0, 4.0]
    with pytest.raises(StudyError, match="another study"):
        run_study(study_from_dict(study), out, workers=1)
    assert json.loads((out / "study.json").read_text()) == manifest


# --------------------------------------------------------------------- 5. smaller
def test_an_interrupted_one_worker_study_says_the_finished_runs_are_kept(
    tmp_path, monkeypatch, capsys
):
    study = {
        "study": {"scenario": "paper_example1", "set": SHORT},
        "axis": [{"key": "controller.c", "values": [2.0, 3.0, 4.0]}],
    }
    path = write_toml(tmp_path / "s.toml", study)
    out = tmp_path / "out"
    calls = []
    real = study_runner._replace_controller

    def interrupt_third(objects, run):  # the third run is interrupted, as by Ctrl-C
        calls.append(run.index)
        if run.index == 2:
            raise SimulationInterrupted("interrupted")
        return real(objects, run)

    monkeypatch.setattr(study_runner, "_replace_controller", interrupt_third)
    code = main(["study", str(path), "--out", str(out), "--workers", "1", "--no-progress"])
    assert code == 130
    err = capsys.readouterr().err
    assert "2 of 3 runs are kept" in err, err
    assert "again" in err  # how to resume
    assert len(read_table(out / "table.parquet")) == 2


def test_zero_workers_are_refused_before_anything_is_written(tmp_path):
    study = {"study": {"scenario": "paper_example1", "set": SHORT}, "axis": []}
    with pytest.raises(StudyError, match="workers"):
        run_study(study_from_dict(study), tmp_path / "out", workers=0)
    assert not (tmp_path / "out").exists()


def test_the_resolved_study_is_written_as_study_toml(tmp_path):
    path = scenario_file(tmp_path / "sc.toml", 0.2)
    study = {
        "study": {"name": "own", "scenario": "sc.toml", "seed": 4},
        "axis": [{"key": "controller.c", "values": [2.0, 3.0]}],
    }
    spec = write_toml(tmp_path / "s.toml", study)
    out = tmp_path / "out"
    outcome = run_study(spec, out, workers=1, limit=0)
    text = (out / "study.toml").read_text()
    assert tomllib.loads(text)["study"]["scenario"] == str(path.resolve())
    again = plan_study(load_study(out / "study.toml"))  # read from its own folder
    assert again.fingerprint() == outcome.plan.fingerprint()


def test_rasmc_sign_on_a_designed_base_is_refused_before_any_run(tmp_path):
    # The sign form takes given gains; on a base whose gains are designed it used to take
    # the two-link arm's c = 3, gamma = 0.05, delta = 2 on any robot.
    base = tmp_path / "designed.toml"
    base.write_text(
        '[robot]\nname = "two_link"\n[reference]\nkind = "constant"\n'
        "[controller]\n[simulation]\nduration = 0.2\n"
    )
    study = {"study": {"scenario": str(base), "controllers": ["rasmc", "rasmc_sign"]}}
    with pytest.raises(StudyError, match="'rasmc_sign'\\) needs given gains"):
        plan_study(study_from_dict(study))
    plan_study(study_from_dict({"study": {**study["study"], "scenario": "paper_example1"}}))
    # gains given in a variant's set are given gains
    study["study"]["controllers"] = ["mysign"]
    gains = {"controller.c": 3.0, "controller.gamma": 0.05, "controller.delta": 2.0}
    study["controllers"] = {"mysign": {"kind": "rasmc_sign", "set": gains}}
    plan = plan_study(study_from_dict(study))
    sc = resolve_scenario(plan.runs[0])
    assert sc.controller["form"] == "sign" and sc.controller["c"] == 3.0


def test_the_report_skips_a_text_axis_in_its_figures(tmp_path):
    # A list axis is stored as JSON text (a pandas string column): not a number to draw
    # against. numpy's issubdtype raised TypeError on pandas' string dtype before.
    study = {
        "study": {"scenario": "paper_example1", "set": SHORT},
        "axis": [{"key": "outputs.metrics_window", "values": [[0.1, 0.2], [5.0, 6.0]]}],
    }
    outcome = run_study(study_from_dict(study), tmp_path / "out", workers=1)
    assert outcome.table["outputs.metrics_window"].tolist() == ["[0.1, 0.2]", "[5.0, 6.0]"]
    page = write_report(outcome.out, tmp_path / "r")
    names = {p.name for p in page.parent.iterdir()}
    assert "box_by_controller.png" in names and "summary.csv" in names
    assert not [n for n in names if n.startswith("error_vs_")]
