"""Scenarios, runs and batches from Python give what the command line gives."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

import slung
from conftest import ROOT, SCENARIOS


def test_run_state_equals_the_csv_export_of_its_log(tmp_path, slung_cli):
    scenario = slung.Scenario.from_path(SCENARIOS / "paper-exp3.toml")
    run = scenario.run(log=str(tmp_path / "run.mcap"))
    assert run.outcome == "delivered"
    subprocess.run([slung_cli, "export", str(tmp_path / "run.mcap"), "--csv", str(tmp_path / "run.csv")], check=True)
    with open(tmp_path / "run.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == list(slung.STATE_COLUMNS)
    exported = np.array(rows[1:], dtype=np.float64)
    state = run.state
    assert list(state) == list(slung.STATE_COLUMNS)
    for j, name in enumerate(slung.STATE_COLUMNS):
        assert state[name].dtype == np.float64
        # Bit for bit: the CSV holds shortest round-trip decimals.
        np.testing.assert_array_equal(state[name], exported[:, j], err_msg=name)
    assert len(state["t"]) == 2066


def test_state_log_decodes_with_the_standard_mcap_protobuf_reader(tmp_path):
    """The log's protobuf schema is all a third-party reader needs: the `mcap` package with
    its protobuf decoder gives every column of every sample, bit for bit."""
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    scenario = slung.Scenario.from_path(SCENARIOS / "paper-exp2.toml")
    run = scenario.run(log=str(tmp_path / "run.mcap"))
    with open(tmp_path / "run.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        decoded = [
            (schema.name, channel.message_encoding, message)
            for schema, channel, _, message in reader.iter_decoded_messages(topics=["/slung/state"])
        ]
    assert {(name, encoding) for name, encoding, _ in decoded} == {("slung.State", "protobuf")}
    for column in slung.STATE_COLUMNS:
        values = np.array([getattr(message, column) for _, _, message in decoded])
        np.testing.assert_array_equal(values, run.state[column], err_msg=column)


def test_summary_equals_the_command_lines(tmp_path, slung_cli):
    path = SCENARIOS / "paper-exp2.toml"
    subprocess.run([slung_cli, "run", str(path), "--seed", "5", "-q", "--summary", str(tmp_path / "s.json")], check=True)
    cli = json.loads((tmp_path / "s.json").read_text())
    assert slung.Scenario.from_path(path).run(seed=5).summary == cli


def test_same_seed_same_run_and_the_seed_drives_the_noise():
    noisy = slung.Scenario.from_path(SCENARIOS / "paper-exp2.toml").with_overrides(
        {"sensor.position_std": 0.003, "sensor.velocity_std": 0.01}
    )
    a, b, c = noisy.run(seed=1), noisy.run(seed=1), noisy.run(seed=2)
    np.testing.assert_array_equal(a.state["x"], b.state["x"])
    assert a.summary == b.summary
    assert not np.array_equal(a.state["x"], c.state["x"])


def test_overrides_take_the_batch_keys_and_are_validated():
    base = slung.Scenario.from_path(SCENARIOS / "paper-exp1.toml")
    faster = base.with_overrides({"mission.forward_speed": 0.6})
    assert faster.run().summary["commanded_speed"] == pytest.approx(0.6)
    assert base.run().summary["commanded_speed"] == pytest.approx(0.3)
    with pytest.raises(slung.ScenarioError) as error:
        base.with_overrides({"load.mass": -1.0})
    assert error.value.key == "load.mass"


def _expected_key(path):
    for line in path.read_text().splitlines():
        if line.startswith("# expect-key: "):
            key = line.removeprefix("# expect-key: ").strip()
            return None if key == "-" else key
    return None


@pytest.mark.parametrize("path", sorted((ROOT / "tests" / "bad").glob("*.toml")), ids=lambda p: p.stem)
def test_scenario_errors_carry_file_line_column_and_key(path):
    with pytest.raises(slung.ScenarioError) as error:
        slung.Scenario.from_path(path)
    e = error.value
    assert isinstance(e, ValueError)
    assert e.file == str(path)
    assert e.line >= 1 and e.column >= 1
    expected = _expected_key(path)
    if expected is not None:
        assert e.key == expected
    assert e.message and e.message in str(e)


def test_an_unreadable_file_has_no_location(tmp_path):
    with pytest.raises(slung.ScenarioError) as error:
        slung.Scenario.from_path(tmp_path / "missing.toml")
    assert (error.value.line, error.value.column, error.value.key) == (None, None, None)
    assert "cannot read" in error.value.message


def test_text_scenarios_and_events():
    text = (SCENARIOS / "ground-take-off-set-down.toml").read_text()
    run = slung.Scenario.from_toml(text).run()
    kinds = [e["event"] for e in run.events]
    assert "load_lift_off" in kinds and "load_touch_down" in kinds
    assert all(a["t"] <= b["t"] for a, b in zip(run.events, run.events[1:]))


def test_batch_equals_the_command_lines(tmp_path, slung_cli):
    (tmp_path / "base.toml").write_text(
        'name = "short"\n[mission]\nstart = [0.0, 0.0]\ntarget = [1.0, 0.0]\nforward_speed = 0.5\n'
        "hold_s = 0.5\nsettle_s = 0.2\n"
    )
    (tmp_path / "spec.toml").write_text(
        'base = "base.toml"\nseed = 3\nruns_per_point = 3\n[grid]\n"mission.forward_speed" = [0.4, 0.6]\n'
        '[random]\n"load.mass" = { uniform = [0.03, 0.07] }\n'
    )
    rows = slung.batch(str(tmp_path / "spec.toml"), threads=2)
    subprocess.run([slung_cli, "batch", str(tmp_path / "spec.toml"), "-o", str(tmp_path / "out"), "-q"], check=True)
    cli = [json.loads(line) for line in (tmp_path / "out" / "runs.jsonl").read_text().splitlines()]
    assert rows == cli
    assert [r["run"] for r in rows] == list(range(6))
    assert rows == slung.batch(str(tmp_path / "spec.toml"), threads=1)


def test_the_plotting_example_runs(tmp_path):
    pytest.importorskip("matplotlib")
    example = ROOT / "crates" / "python" / "examples" / "plot_run.py"
    done = subprocess.run([sys.executable, str(example), str(tmp_path / "run.png")], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "run.png").stat().st_size > 10_000
    assert "paper-exp3: delivered" in done.stdout


def test_the_lattice_planner_flies_from_python_and_reports_what_it_did():
    # The paper's experiment 3 with the planner instead of the field (issue #17).
    base = slung.Scenario.from_path(SCENARIOS / "paper-exp3.toml")
    planned = base.with_overrides({"avoidance.kind": "lattice_planner"})
    run = planned.run()
    summary = run.summary
    assert summary["outcome"] == "delivered"
    assert summary["planner"]["blocked_replans"] == 0
    assert summary["planner"]["replans"] > 100
    assert summary["min_clearance_vehicle"] > 0.3
    # The field's runs carry no planner record.
    assert "planner" not in base.run().summary
    with pytest.raises(slung.ScenarioError) as error:
        base.with_overrides({"avoidance.planner.speed_factors": [0.5, 0.4, 0.3, 0.0]})
    assert error.value.key == "avoidance.planner.speed_factors"


def test_a_release_is_in_the_summary_and_the_load_falls_in_the_state(tmp_path, slung_cli):
    path = SCENARIOS / "air-drop.toml"
    run = slung.Scenario.from_path(path).run()
    release = run.summary["release"]
    assert run.outcome == "delivered"
    assert release["landing_error_m"] < 0.005
    assert release["detection_delay_s"] is None
    # The load falls from the release to the floor (its centre one radius up) and rests there.
    after = run.state["t"] >= release["time_s"]
    assert run.state["load_z"][after][0] > 0.6
    assert run.state["load_z"][-1] == pytest.approx(0.05, abs=1e-3)
    assert [e for e in run.events if e["event"] == "release"][0]["t"] == release["time_s"]
    subprocess.run([slung_cli, "run", str(path), "-q", "--summary", str(tmp_path / "s.json")], check=True)
    assert json.loads((tmp_path / "s.json").read_text())["release"] == release


def test_a_teams_events_name_their_vehicle():
    # coop-ground-set-down: each vehicle lifts off and its cable goes taut before the load leaves
    # the floor; the load's own events name no vehicle. The times are the summary's.
    run = slung.Scenario.from_path(SCENARIOS / "coop-ground-set-down.toml").run()
    assert run.outcome == "delivered"
    cable = run.summary["cable"]
    load = {e["event"]: e["t"] for e in run.events if "vehicle" not in e}
    assert load == {"load_lift_off": cable["lift_off_s"], "load_touch_down": cable["set_down_s"]}
    for vehicle in range(3):
        own = [e for e in run.events if e.get("vehicle") == vehicle]
        first = {kind: min(e["t"] for e in own if e["event"] == kind) for kind in ("vehicle_lift_off", "taut")}
        assert first["vehicle_lift_off"] <= first["taut"] < cable["lift_off_s"], own
        assert own[-1]["event"] == "slack" and own[-1]["t"] > cable["set_down_s"]
    assert sum(e["event"] == "slack" for e in run.events) == cable["slack_events"]


def test_a_team_runs_from_python_with_a_column_per_vehicle(tmp_path, slung_cli):
    path = SCENARIOS / "coop-two-exp3.toml"
    run = slung.Scenario.from_path(path).run()
    assert run.outcome == "delivered"
    state = run.state
    for name in ("front", "back"):
        for what in ("x", "y", "z", "roll", "pitch", "yaw", "tension"):
            assert len(state[f"{name}_{what}"]) == len(state["t"])
    # Every vehicle on its cable's sphere around the load, at every sample.
    for name in ("front", "back"):
        offset = np.stack([state[f"{name}_{a}"] - state[f"load_{a}"] for a in "xyz"])
        np.testing.assert_allclose(np.linalg.norm(offset, axis=0), 0.873, atol=1e-9)
    assert len(state["t"]) == 2157  # 21.567 s at 100 Hz
    team = run.summary["team"]
    assert [v["name"] for v in team["vehicles"]] == ["front", "back"]
    # The summary's minimum is over every physics step, the state's over its 100 Hz samples.
    sampled, every_step = min(state["front_tension"]), team["vehicles"][0]["min_tension_n"]
    assert every_step <= sampled <= every_step * (1 + 1e-4)
    subprocess.run([slung_cli, "run", str(path), "-q", "--summary", str(tmp_path / "s.json")], check=True)
    assert json.loads((tmp_path / "s.json").read_text())["team"] == team
    # The log holds the same rows: exported as CSV, every column equals run.state's.
    logged = slung.Scenario.from_path(path).run(log=tmp_path / "team.mcap")
    assert logged.summary == run.summary
    csv = tmp_path / "team.csv"
    subprocess.run([slung_cli, "export", str(tmp_path / "team.mcap"), "--csv", str(csv)], check=True)
    header = csv.read_text().splitlines()[0].split(",")
    assert header == list(state.keys())
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    for k, name in enumerate(header):
        np.testing.assert_array_equal(table[:, k], state[name])
