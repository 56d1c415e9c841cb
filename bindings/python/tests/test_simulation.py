"""angioforce.Simulation: the trace against `angioforce simulate` (bit for bit), the no-copy node
view, stepping, overrides and bad input (docs/embedding.md, "Python")."""

import os
import subprocess

import numpy as np
import pytest

import angioforce

FLOAT_COLUMNS = [c for c in angioforce.TRACE_COLUMNS if c != "contacts"]


def simulate_cli(cli, tmp_path, *args):
    out = tmp_path / "trace.csv"
    r = subprocess.run([cli, "simulate", *args, "--out", str(out)], capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return angioforce.read_trace_csv(out)


def assert_bitwise_equal(py_trace, csv_trace):
    # same rows, same bits: the CSV holds shortest round-trip text, so float() is exact; a
    # non-finite value is an empty field there (NaN here), so compare where the CSV is finite
    n = len(csv_trace["t"])
    assert n > 0
    for c in FLOAT_COLUMNS:
        a, b = py_trace[c], csv_trace[c]
        assert a.shape == (n,), c
        finite = np.isfinite(b)
        assert np.array_equal(~np.isfinite(a), ~finite), c
        diff = np.flatnonzero(a[finite].view(np.uint64) != b[finite].view(np.uint64))
        assert diff.size == 0, f"{c}: first differing row {diff[:1]}: {a[finite][diff[:1]]} vs " \
                               f"{b[finite][diff[:1]]}"
    assert np.array_equal(py_trace["contacts"], csv_trace["contacts"])


def test_bend_24s_trace_equals_cli_bit_for_bit(cli, tmp_path):
    # expected: the same 24000 rows as `angioforce simulate --scenario bend`, every bit equal
    csv = simulate_cli(cli, tmp_path, "--scenario", "bend")
    sim = angioforce.Simulation("bend")
    trace = sim.run()
    assert len(csv["t"]) == 24000
    assert trace["t"][-1] == 24.0
    assert_bitwise_equal(trace, csv)
    # the wire touched the wall (the trace is not trivially zero)
    assert trace["contacts"].max() > 0 and np.abs(trace["f_collision"]).max() > 0.0


def test_custom_trajectory_with_rotation_and_fed_start_equals_cli(cli, tmp_path):
    # a trajectory that starts inside the vessel (fed there first) and rotates, on a coarse wire
    traj = np.array([[0.0, 0.01, 0.0], [0.5, 0.015, 1.0], [1.5, 0.02, -0.5]])
    path = tmp_path / "traj.csv"
    with open(path, "w") as f:
        f.write("t,insertion,rotation\n")
        for row in traj:
            f.write(",".join(repr(float(v)) for v in row) + "\n")
    csv = simulate_cli(cli, tmp_path, "--scenario", "bend", "--trajectory", str(path),
                       "--set", "instrument.n_nodes=60")
    sim = angioforce.Simulation("bend", {"instrument.n_nodes": 60})
    trace = sim.run(traj)
    assert_bitwise_equal(trace, csv)
    # the mapping form gives the same
    sim2 = angioforce.Simulation("bend", ["instrument.n_nodes=60"])
    trace2 = sim2.run({"t": traj[:, 0], "insertion": traj[:, 1], "rotation": traj[:, 2]})
    for c in FLOAT_COLUMNS:
        assert np.array_equal(trace[c], trace2[c], equal_nan=True)


def test_nodes_is_a_read_only_view_without_copy():
    sim = angioforce.Simulation("straight", {"instrument.n_nodes": 20})
    nodes = sim.nodes
    assert nodes.shape == (20, 3) and nodes.dtype == np.float64
    assert not nodes.flags.writeable and not nodes.flags.owndata
    with pytest.raises(ValueError):
        nodes[0, 0] = 1.0
    # two reads share one buffer: no copy
    assert np.shares_memory(nodes, sim.nodes)
    before = nodes[-1].copy()
    for _ in range(50):
        sim.step(0.002 * sim.time / 0.05 + 1e-4, 0.0)
    # the old view sees the new state (it is the engine's buffer), and equals the report's tip
    assert not np.array_equal(before, nodes[-1])
    r = sim.report
    assert (nodes[-1] == [r["tip_x"], r["tip_y"], r["tip_z"]]).all()
    # the view keeps the simulation alive
    del sim
    assert np.isfinite(nodes).all()
    # reset keeps the buffer: the view stays valid and shows the initial state again
    sim = angioforce.Simulation("straight", {"instrument.n_nodes": 20})
    v = sim.nodes
    x0 = v.copy()
    sim.step(0.001, 0.0)
    sim.reset()
    assert np.shares_memory(v, sim.nodes) and np.array_equal(v, x0)


def test_step_advances_time_and_report_has_the_trace_columns():
    sim = angioforce.Simulation("straight", {"instrument.n_nodes": 30})
    assert sim.n_steps == 0 and sim.time == 0.0
    for j in range(1, 11):
        sim.step(0.0001 * j, 0.0)
    assert sim.n_steps == 10
    assert sim.time == pytest.approx(10 * sim.dt, rel=1e-12)
    r = sim.report
    assert set(angioforce.TRACE_COLUMNS) <= set(r)
    assert r["insertion"] == pytest.approx(0.001, abs=1e-15)
    assert isinstance(r["contacts"], int)


def test_run_continues_from_the_current_state():
    # stepping 100 steps then run() to 0.2 s gives the same end state as one run() to 0.2 s
    traj = np.array([[0.0, 0.0, 0.0], [0.2, 0.002, 0.0]])
    a = angioforce.Simulation("straight", {"instrument.n_nodes": 30})
    whole = a.run(traj)
    b = angioforce.Simulation("straight", {"instrument.n_nodes": 30})
    first = b.run(np.array([[0.0, 0.0, 0.0], [0.1, 0.001, 0.0]]))
    rest = b.run(traj)
    assert len(first["t"]) + len(rest["t"]) == len(whole["t"]) == 200
    assert np.array_equal(np.concatenate([first["f_collision"], rest["f_collision"]]),
                          whole["f_collision"])
    assert np.array_equal(a.nodes, b.nodes)
    with pytest.raises(angioforce.InputError, match="before the simulation time"):
        b.run(np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0]]))


def test_overrides_as_mapping_take_json_values():
    sim = angioforce.Simulation("bend", {"instrument.n_nodes": 40,
                                         "instrument.preset": "paper-guidewire",
                                         "sim.dt_s": 0.0005})
    assert sim.n_nodes == 40 and sim.dt == 0.0005
    assert '"paper-guidewire"' in sim.scenario_json
    assert sim.name == "bend"


def test_scenario_path(source_dir):
    path = os.path.join(source_dir, "scenarios", "bend.json")
    from pathlib import Path
    sim = angioforce.Simulation(Path(path), {"instrument.n_nodes": 30})
    assert sim.name == "bend" and sim.n_nodes == 30


def cli_error(cli, tmp_path, *args):
    r = subprocess.run([cli, "simulate", *args, "--out", str(tmp_path / "x.csv")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode != 0
    return r.stderr


@pytest.mark.parametrize("scenario,overrides,cli_args,needle", [
    ("no-such-scenario", {}, ["--scenario", "no-such-scenario"], "no-such-scenario"),
    ("bend", {"instrument.radius_m": -0.001},
     ["--scenario", "bend", "--set", "instrument.radius_m=-0.001"], "radius"),
    ("bend", {"instrument.n_nodes": 2},
     ["--scenario", "bend", "--set", "instrument.n_nodes=2"], "n_nodes"),
    ("bend", {"vessel.no_such_key": 1},
     ["--scenario", "bend", "--set", "vessel.no_such_key=1"], "no_such_key"),
])
def test_bad_input_raises_input_error_with_the_engines_message(cli, tmp_path, scenario,
                                                               overrides, cli_args, needle):
    with pytest.raises(angioforce.InputError) as e:
        angioforce.Simulation(scenario, overrides)
    msg = str(e.value)
    assert needle in msg and "\n" not in msg
    # the same one-line message as the CLI prints
    assert msg in cli_error(cli, tmp_path, *cli_args)
    assert isinstance(e.value, ValueError)


def test_bad_json_file_names_file_and_line(tmp_path):
    p = tmp_path / "bad.json"
    p.write_text('{\n  "name": "x",\n  "vessel": {\n')
    with pytest.raises(angioforce.InputError, match=r"bad\.json:\d+"):
        angioforce.Simulation(str(p))


def test_bad_trajectories():
    sim = angioforce.Simulation("straight", {"instrument.n_nodes": 20})
    with pytest.raises(angioforce.InputError, match="not after the previous"):
        sim.run(np.array([[0.0, 0.0, 0.0], [0.0, 0.001, 0.0]]))
    with pytest.raises(angioforce.InputError, match="non-finite"):
        sim.run(np.array([[0.0, 0.0, 0.0], [0.1, np.nan, 0.0]]))
    with pytest.raises(angioforce.InputError, match=r"\(N, 3\)"):
        sim.run(np.zeros((4, 2)))
    with pytest.raises(angioforce.InputError, match="missing key 'rotation'"):
        sim.run({"t": [0, 1], "insertion": [0, 0]})
    with pytest.raises(TypeError):
        angioforce.Simulation("straight", "instrument.n_nodes=20")
    assert sim.n_steps == 0  # nothing ran


def test_non_finite_step_input_is_rejected_not_propagated():
    sim = angioforce.Simulation("straight", {"instrument.n_nodes": 20})
    sim.step(0.001, 0.0)
    sim.step(float("nan"), 0.0)
    assert np.isfinite(sim.nodes).all()
    assert sim.report["events"] != 0
