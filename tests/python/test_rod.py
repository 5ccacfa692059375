"""The rod simulator from Python: the same scene steps bit for bit as `rodsim simulate` (classical
and learned guesses, with contacts), the state is read as numpy views without copies, and bad
scenes and options raise rodsim's messages."""
import json
import subprocess

import numpy as np
import pytest

import warmstart as ws
from conftest import SOURCE_DIR, program

SCENES = SOURCE_DIR / "scenes"
MODELS = SOURCE_DIR / "models"


def rodsim_run(tmp_path, scene, steps, *flags):
    trajectory, summary = tmp_path / "trajectory.json", tmp_path / "summary.json"
    subprocess.run([program("rodsim"), "simulate", "--scene", str(scene), "--steps", str(steps),
                    "--frame-every", "1", "--trajectory", str(trajectory), "--summary",
                    str(summary), "--quiet", *flags], check=True, capture_output=True)
    return json.loads(trajectory.read_text()), json.loads(summary.read_text())


def frame_arrays(frame):
    positions = np.array([p for rod in frame["positions"] for p in rod])
    orientations = np.array([q for rod in frame["orientations"] for q in rod])  # w, x, y, z
    return positions, orientations


@pytest.mark.parametrize("scene, steps, model", [
    ("bending_rod.json", 100, None),
    ("bending_rod.json", 40, "bending.json"),
    ("helix_on_ground.json", 60, None),
])
def test_python_stepping_matches_rodsim_bit_for_bit(tmp_path, scene, steps, model):
    flags = ["--model", str(MODELS / model)] if model else []
    trajectory, summary = rodsim_run(tmp_path, SCENES / scene, steps, *flags)
    sim = ws.rod.Simulator(SCENES / scene, {"steps": steps},
                           model=str(MODELS / model) if model else None)
    assert sim.warm_start_name == summary["warm_start"]
    assert sim.solver_name == summary["solver"]
    frames = trajectory["frames"]
    assert len(frames) == steps + 1
    positions, orientations = frame_arrays(frames[0])
    assert np.array_equal(sim.positions, positions)
    step_summaries = []
    for frame in frames[1:]:
        step_summaries.append(sim.step())
        positions, orientations = frame_arrays(frame)
        assert sim.time == frame["time"]
        assert np.array_equal(sim.positions, positions)
        assert np.array_equal(sim.orientations[:, [3, 0, 1, 2]], orientations)
    assert [s.num_inner_iterations for s in step_summaries] == summary["series"]["inner_iterations"]
    assert [s.num_outer_iterations for s in step_summaries] == summary["series"]["outer_iterations"]
    assert [s.violation for s in step_summaries] == summary["series"]["residual"]


@pytest.mark.parametrize("scene, steps", [("bending_rod.json", 60), ("helix_on_ground.json", 60)])
def test_the_deflated_solver_steps_bit_for_bit_as_rodsim(tmp_path, scene, steps):
    # The recycled space lives in the one solver object of the run, in rodsim as in Python; with
    # contacts too (alternating, 4 outer iterations as in the paper: the system keeps its size),
    # combined with a classical guess.
    trajectory, summary = rodsim_run(tmp_path, SCENES / scene, steps, "--solver", "deflated_cg",
                                     "--recycled-dimension", "6", "--guess", "projection",
                                     "--contact-projection", "alternating",
                                     "--outer-iterations", "4")
    sim = ws.rod.Simulator(SCENES / scene, {"steps": steps, "solver.type": "deflated_cg",
                                            "solver.recycled_dimension": 6,
                                            "solver.contact_projection": "alternating",
                                            "solver.outer_iterations": 4,
                                            "warm_start.type": "projection"})
    assert sim.solver_name == summary["solver"] == "deflated_conjugate_gradient(jacobi,6)"
    assert sim.warm_start_name == summary["warm_start"]
    step_summaries = []
    for frame in trajectory["frames"][1:]:
        step_summaries.append(sim.step())
        positions, orientations = frame_arrays(frame)
        assert np.array_equal(sim.positions, positions)
        assert np.array_equal(sim.orientations[:, [3, 0, 1, 2]], orientations)
    assert [s.num_inner_iterations for s in step_summaries] == summary["series"]["inner_iterations"]
    assert summary["failed_solves"] == 0


def test_state_arrays_are_read_only_views_that_follow_the_state():
    sim = ws.rod.Simulator(SCENES / "bending_rod.json")
    positions, multipliers = sim.positions, sim.multipliers
    assert positions.shape == (sim.num_segments, 3) and not positions.flags.writeable
    assert sim.orientations.shape == (sim.num_segments, 4)
    assert sim.velocities.shape == sim.angular_velocities.shape == (sim.num_segments, 3)
    assert multipliers.shape == (6 * sim.num_joints,) and not multipliers.any()
    before = positions.copy()
    summary = sim.step()
    # The same arrays show the new state: no copies were made.
    assert not np.array_equal(positions, before) and multipliers.any()
    assert np.shares_memory(positions, sim.positions)
    assert np.allclose(np.linalg.norm(sim.orientations, axis=1), 1.0)
    assert summary.num_outer_iterations >= 1 and summary.finite
    assert set(summary.seconds) >= {"predict", "assemble", "guess", "solve", "total"}
    with pytest.raises(ValueError):
        positions[0, 0] = 1.0
    # A view outlives the simulator object's name.
    del sim
    assert positions.shape[1] == 3 and np.isfinite(positions).all()


def test_run_reset_and_the_scene_as_a_dict():
    sim = ws.rod.Simulator(SCENES / "bending_rod.json", {"steps": 5})
    summaries = sim.run()
    assert len(summaries) == 5 and sim.num_steps_taken == 5
    after_five = sim.positions.copy()
    view = sim.positions
    sim.reset()
    assert sim.num_steps_taken == 0 and sim.time == 0
    assert not np.array_equal(view, after_five)
    again = ws.rod.Simulator(sim.scene)  # every key spelled out, read back
    again.run(5)
    assert np.array_equal(again.positions, after_five)


def test_bad_scenes_and_options_raise_rodsim_messages(tmp_path):
    with pytest.raises(ValueError, match="missing.json"):
        ws.rod.Simulator(tmp_path / "missing.json")
    with pytest.raises(ValueError, match="relative_tolerance"):
        ws.rod.Simulator(SCENES / "bending_rod.json", {"solver.relative_tolerance": 2.0})
    with pytest.raises(ValueError, match="solver.type"):
        ws.rod.Simulator(SCENES / "bending_rod.json", {"solver.type": "magic"})
    with pytest.raises(ValueError, match=r"solver.recycled_dimension: value '0' is out of range \(\[1, 256\], an integer\)"):
        ws.rod.Simulator(SCENES / "bending_rod.json", {"solver.type": "deflated_cg",
                                                       "solver.recycled_dimension": 0})
    with pytest.raises(ValueError, match="model"):
        ws.rod.Simulator(SCENES / "bending_rod.json", model=str(tmp_path / "none.json"))
    with pytest.raises(ValueError, match="combine_with"):
        ws.rod.Simulator(SCENES / "bending_rod.json", combine_with="projection")


@pytest.mark.parametrize("encoding, flag", [(None, "paper"),
                                            ({"positions": "rod_relative",
                                              "target": "correction_to_previous"}, "correction")])
def test_generate_gives_the_samples_of_rodsim_generate(tmp_path, encoding, flag):
    path = tmp_path / "data.bin"
    subprocess.run([program("rodsim"), "generate", "--scenario", "bending_rod", "--trajectories",
                    "3", "--steps", "5", "--seed", "4", "--encoding", flag, "--out", str(path)],
                   check=True, capture_output=True)
    ours = ws.rod.generate("bending_rod", num_trajectories=3, num_steps=5, seed=4, encoding=encoding)
    theirs = ws.rod.load_dataset(str(path))
    assert ours["encoding"] == theirs["encoding"]
    assert len(ours["samples"]) == len(theirs["samples"]) == 15
    for a, b in zip(ours["samples"], theirs["samples"]):
        assert a.keys() == b.keys()
        for key in a:
            assert np.array_equal(a[key], b[key]), key
    sample = ours["samples"][0]
    n = sample["node_features"].shape[0]
    assert sample["node_features"].shape == (n, 14) and sample["edge_targets"].shape == (n - 1, 6)


def test_generate_rejects_bad_options():
    with pytest.raises(ValueError, match="num_trajectories must be >= 1"):
        ws.rod.generate(num_trajectories=0)
    with pytest.raises(ValueError, match="scenario: 'bridge' is not one of bending_rod, helix"):
        ws.rod.generate("bridge")
    with pytest.raises(ValueError, match="encoding"):
        ws.rod.generate(encoding={"target": "everything"})
