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


def test_warm_started_multipliers_step_bit_for_bit_as_rodsim_and_report_their_starts(tmp_path):
    # solver.multiplier_warm_start from Python: the same steps as rodsim's flag, and the step
    # summaries count the starts the run summary counts.
    steps = 40
    trajectory, summary = rodsim_run(tmp_path, SCENES / "helix_on_ground.json", steps,
                                     "--multiplier-warm-start", "all")
    sim = ws.rod.Simulator(SCENES / "helix_on_ground.json",
                           {"steps": steps, "solver.multiplier_warm_start": "all"})
    step_summaries = [sim.step() for _ in range(steps)]
    positions, _ = frame_arrays(trajectory["frames"][-1])
    assert np.array_equal(sim.positions, positions)
    convergence = summary["convergence"]
    assert sum(s.num_multiplier_warm_starts for s in step_summaries) == \
        convergence["multiplier_warm_starts"] > 0
    assert sum(s.num_rejected_multiplier_warm_starts for s in step_summaries) == \
        convergence["rejected_multiplier_warm_starts"]
    assert sum(s.num_multiplier_warm_start_retries for s in step_summaries) == \
        convergence["multiplier_warm_start_retries"]
    with pytest.raises(ValueError, match="solver.multiplier_warm_start"):
        ws.rod.Simulator(SCENES / "bending_rod.json", {"solver.multiplier_warm_start": "contacts"})


def test_split_steps_step_bit_for_bit_as_rodsim_and_report_their_substeps(tmp_path):
    # max_substeps from Python: the soft rod with a cap of 3 outer iterations splits some steps;
    # the same states as rodsim's --max-substeps, and the step summaries' substeps and abandoned
    # attempts are the run summary's.
    steps = 60
    trajectory, summary = rodsim_run(tmp_path, SCENES / "soft_rod_length.json", steps,
                                     "--outer-iterations", "3", "--max-substeps", "8")
    sim = ws.rod.Simulator(SCENES / "soft_rod_length.json",
                           {"steps": steps, "solver.outer_iterations": 3, "max_substeps": 8})
    step_summaries = [sim.step() for _ in range(steps)]
    positions, _ = frame_arrays(trajectory["frames"][-1])
    assert np.array_equal(sim.positions, positions)
    assert [s.num_substeps for s in step_summaries] == summary["series"]["substeps"]
    assert sum(s.num_abandoned_attempts for s in step_summaries) == \
        summary["convergence"]["abandoned_attempts"] > 0
    assert sum(s.num_substeps > 1 for s in step_summaries) == summary["convergence"]["split_steps"]
    assert sum(s.num_stalled_projections for s in step_summaries) == \
        summary["convergence"]["stalled_projections"]
    assert summary["convergence"]["unconverged_steps"] == 0
    with pytest.raises(ValueError, match="max_substeps"):
        ws.rod.Simulator(SCENES / "bending_rod.json", {"max_substeps": 1})


def test_warm_started_split_steps_step_bit_for_bit_as_rodsim(tmp_path):
    # max_substeps with solver.multiplier_warm_start "all" (refused until each attempt started
    # from the step's start): accepted from Python, some steps split, the same states as rodsim.
    steps = 60
    trajectory, summary = rodsim_run(tmp_path, SCENES / "soft_rod_length.json", steps,
                                     "--outer-iterations", "3", "--max-substeps", "8",
                                     "--multiplier-warm-start", "all")
    sim = ws.rod.Simulator(SCENES / "soft_rod_length.json",
                           {"steps": steps, "solver.outer_iterations": 3, "max_substeps": 8,
                            "solver.multiplier_warm_start": "all"})
    step_summaries = [sim.step() for _ in range(steps)]
    positions, _ = frame_arrays(trajectory["frames"][-1])
    assert np.array_equal(sim.positions, positions)
    assert [s.num_substeps for s in step_summaries] == summary["series"]["substeps"]
    assert summary["convergence"]["split_steps"] > 0
    assert sum(s.num_multiplier_warm_starts for s in step_summaries) == \
        summary["convergence"]["multiplier_warm_starts"] > 0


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


def rodsim_generate(tmp_path, *flags):
    """`rodsim generate --scenario bending_rod FLAGS`, read back with load_dataset."""
    path = tmp_path / "data.bin"
    subprocess.run([program("rodsim"), "generate", "--scenario", "bending_rod", *flags, "--out",
                    str(path)], check=True, capture_output=True)
    return ws.rod.load_dataset(str(path))


def assert_same_samples(ours, theirs, count):
    """The two data sets hold `count` samples each, equal array by array."""
    assert len(ours["samples"]) == len(theirs["samples"]) == count
    for a, b in zip(ours["samples"], theirs["samples"]):
        assert a.keys() == b.keys()
        for key in a:
            assert np.array_equal(a[key], b[key]), key


@pytest.mark.parametrize("encoding, flag", [(None, "paper"),
                                            ({"positions": "rod_relative",
                                              "target": "correction_to_previous"}, "correction")])
def test_generate_gives_the_samples_of_rodsim_generate(tmp_path, encoding, flag):
    ours = ws.rod.generate("bending_rod", num_trajectories=3, num_steps=5, seed=4, encoding=encoding)
    theirs = rodsim_generate(tmp_path, "--trajectories", "3", "--steps", "5", "--seed", "4",
                             "--encoding", flag)
    assert ours["encoding"] == theirs["encoding"]
    assert_same_samples(ours, theirs, 15)
    sample = ours["samples"][0]
    n = sample["node_features"].shape[0]
    assert sample["node_features"].shape == (n, 14) and sample["edge_targets"].shape == (n - 1, 6)


def test_generate_with_system_blocks_and_cg_tolerances_gives_rodsim_generates_samples(tmp_path):
    ours = ws.rod.generate("bending_rod", num_trajectories=2, num_steps=4, seed=3,
                           system_blocks=True, cg_tolerances=[1e-2, 1e-5])
    theirs = rodsim_generate(tmp_path, "--trajectories", "2", "--steps", "4", "--seed", "3",
                             "--system-blocks", "--cg-tolerances", "1e-2,1e-5")
    assert ours["metadata"]["driven_by"] == theirs["metadata"]["driven_by"]
    assert_same_samples(ours, theirs, 8)
    sample = ours["samples"][0]
    m = sample["edge_targets"].shape[0]
    diagonal, upper = sample["system_diagonal"], sample["system_upper"]
    assert diagonal.shape == (m, 6, 6) and upper.shape == (m - 1, 6, 6)
    assert diagonal.dtype == np.float64
    # S is symmetric positive definite: its diagonal blocks are, to the round-off of their
    # assembly (J M^-1 J^T, entries from 1e-16 to 1e5), relative to the largest entry.
    asymmetry = np.abs(diagonal - diagonal.transpose(0, 2, 1)).max()
    assert asymmetry <= 1e-12 * np.abs(diagonal).max()
    assert all(np.linalg.eigvalsh(block).min() > 0 for block in diagonal)
    # The tolerances drive different trajectories: the CG-driven sets differ from the direct one.
    direct = ws.rod.generate("bending_rod", num_trajectories=2, num_steps=4, seed=3)
    assert not np.array_equal(direct["samples"][-1]["node_features"],
                              ours["samples"][-1]["node_features"])
    assert "system_diagonal" not in direct["samples"][0]


def test_generate_rejects_bad_options():
    with pytest.raises(ValueError, match="num_trajectories must be >= 1"):
        ws.rod.generate(num_trajectories=0)
    with pytest.raises(ValueError, match="scenario: 'bridge' is not one of bending_rod, helix"):
        ws.rod.generate("bridge")
    with pytest.raises(ValueError, match="encoding"):
        ws.rod.generate(encoding={"target": "everything"})
    with pytest.raises(ValueError, match=r"cg_tolerances: 2\.0+ is not in \(0, 1\)"):
        ws.rod.generate(num_trajectories=1, num_steps=1, cg_tolerances=[2.0])


# Scenes built in code: a dict with the scene file's keys, read by the same parser.
@pytest.mark.parametrize("scene, steps", [("bending_rod.json", 60), ("helix_on_ground.json", 40),
                                          ("rod_on_rod.json", 30), ("tree.json", 3)])
def test_a_dict_equal_to_a_scene_file_steps_bit_for_bit_as_the_file(scene, steps):
    path = SCENES / scene
    from_file = ws.rod.Simulator(path, {"steps": steps})
    from_dict = ws.rod.Simulator(json.loads(path.read_text()), {"steps": steps})
    assert from_dict.scene == from_file.scene
    assert from_dict.solver_name == from_file.solver_name
    for _ in range(steps):
        ours, theirs = from_dict.step(), from_file.step()
        assert ours.num_inner_iterations == theirs.num_inner_iterations
        assert ours.violations == theirs.violations
        for name in ("positions", "orientations", "velocities", "angular_velocities",
                     "multipliers"):
            assert np.array_equal(getattr(from_dict, name), getattr(from_file, name)), name
    assert from_dict.time == from_file.time


def two_rods_scene(vector=lambda *v: list(v)):
    """A scene written in code: two straight rods under gravity, one of them pinned at both ends."""
    rod = {"shape": "straight", "segments": 12, "length": 1.5, "radius": 0.02, "density": 800,
           "young_modulus": 2e5, "torsion_modulus": 8e4, "direction": vector(1.0, 0.0, 0.0)}
    return {"time_step": 0.01, "steps": 20, "gravity": vector(0.0, -9.81, 0.0),
            "solver": {"type": "cg", "relative_tolerance": 1e-8, "outer_iterations": 3},
            "warm_start": {"type": "projection"},
            "rods": [dict(rod, origin=vector(0.0, 0.0, 0.0), fixed="first"),
                     dict(rod, origin=vector(0.0, 0.5, 0.0), fixed="both")]}


def test_a_scene_built_in_code_with_numpy_values_steps_as_its_json_file(tmp_path):
    path = tmp_path / "two_rods.json"
    path.write_text(json.dumps(two_rods_scene()))
    from_file = ws.rod.Simulator(path)
    from_numpy = ws.rod.Simulator(two_rods_scene(lambda *v: np.array(v)), source="two rods")
    assert from_numpy.num_segments == 24 and len(from_numpy.rods) == 2
    from_numpy.run(), from_file.run()
    assert np.array_equal(from_numpy.positions, from_file.positions)
    assert np.array_equal(from_numpy.multipliers, from_file.multipliers)
    assert from_numpy.summary()["scene"] == "two rods"


@pytest.mark.parametrize("change", [
    lambda s: s["rods"][1].update(radius=-0.02),
    lambda s: s["rods"][0].update(colour="red"),
    lambda s: s["solver"].update(type="magic"),
    lambda s: s.update(steps=2.5),
    lambda s: s.update(gravity=[0, -9.81]),
    lambda s: s.pop("rods"),
], ids=["range", "unknown key", "choice", "type", "shape", "no rods"])
def test_a_bad_dict_scene_raises_the_file_message_naming_the_key(tmp_path, change):
    scene = two_rods_scene()
    change(scene)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(scene))
    with pytest.raises(ValueError) as from_file:
        ws.rod.Simulator(path)
    with pytest.raises(ValueError) as from_dict:
        ws.rod.Simulator(scene)
    assert str(from_dict.value) == str(from_file.value).replace(str(path), "<dict>")


def test_values_json_cannot_hold_are_refused_naming_the_key():
    scene = two_rods_scene()
    scene["rods"][0]["length"] = float("nan")
    with pytest.raises(ValueError, match=r"^<dict>: rods\[0\].length: nan is not a JSON number"):
        ws.rod.Simulator(scene)
    scene = two_rods_scene()
    scene["gravity"] = {1, 2}
    with pytest.raises(ValueError, match="^my scene: gravity: a set is not a scene value"):
        ws.rod.Simulator(scene, source="my scene")
    with pytest.raises(ValueError, match=r"^<dict>: <root>: key 3 is not a str"):
        ws.rod.Simulator({3: 1})
    with pytest.raises(ValueError, match="source: only for a scene given as a dict"):
        ws.rod.Simulator(SCENES / "bending_rod.json", source="x")


# The run's summary and trajectory, from rodsim's own writers.
def without_times(value):
    """The summary without its wall times (the only fields two identical runs do not share)."""
    if isinstance(value, dict):
        return {k: without_times(v) for k, v in value.items()
                if k not in ("seconds", "analysis_seconds")}
    return value


@pytest.mark.parametrize("scene, steps, frame_every", [("bending_rod.json", 30, 1),
                                                       ("bending_rod.json", 30, 7),
                                                       ("helix_on_ground.json", 25, 4)])
def test_a_python_run_writes_the_summary_and_trajectory_rodsim_writes(tmp_path, scene, steps,
                                                                      frame_every):
    trajectory, summary = tmp_path / "trajectory.json", tmp_path / "summary.json"
    subprocess.run([program("rodsim"), "simulate", "--scene", str(SCENES / scene), "--steps",
                    str(steps), "--frame-every", str(frame_every), "--trajectory", str(trajectory),
                    "--summary", str(summary), "--quiet"], check=True, capture_output=True)
    sim = ws.rod.Simulator(SCENES / scene, frame_every=frame_every)
    sim.run(steps // 2)
    for _ in range(steps - steps // 2):
        sim.step()  # stepped from Python, one call at a time
    sim.write_trajectory(tmp_path / "python_trajectory.json")
    assert (tmp_path / "python_trajectory.json").read_bytes() == trajectory.read_bytes()
    assert sim.trajectory() == json.loads(trajectory.read_text())
    ours, theirs = sim.summary(), json.loads(summary.read_text())
    assert without_times(ours) == without_times(theirs)
    assert ours["seconds"].keys() == theirs["seconds"].keys()
    assert 0 < ours["seconds"]["total"]
    sim.write_summary(tmp_path / "python_summary.json")
    assert without_times(json.loads((tmp_path / "python_summary.json").read_text())) == \
        without_times(theirs)


def test_the_trajectory_follows_resets_and_needs_frames(tmp_path):
    sim = ws.rod.Simulator(SCENES / "bending_rod.json", frame_every=2)
    sim.run(3)
    frames = sim.trajectory()["frames"]
    assert [f["time"] for f in frames] == pytest.approx([0, 0.04, 0.06])  # every 2nd and the last
    sim.step()
    assert len(sim.trajectory()["frames"]) == 3  # steps 2 and 4: the last is a kept one
    assert sim.summary()["steps"] == 4
    sim.reset()
    assert sim.summary()["steps"] == 0 and len(sim.trajectory()["frames"]) == 1
    with pytest.raises(ValueError,
                       match="no frames were kept: create the Simulator with frame_every"):
        ws.rod.Simulator(SCENES / "bending_rod.json").trajectory()
    with pytest.raises(ValueError, match="frame_every = 0 must be >= 1"):
        ws.rod.Simulator(SCENES / "bending_rod.json", frame_every=0)
    with pytest.raises(ValueError, match="cannot write the file"):
        sim.write_summary(tmp_path / "missing" / "summary.json")


def test_rodsim_view_reads_a_python_run(tmp_path):
    sim = ws.rod.Simulator(SCENES / "bending_rod.json", frame_every=1)
    sim.run(10)
    sim.write_trajectory(tmp_path / "t.json")
    sim.write_summary(tmp_path / "s.json")
    view = lambda trajectory: subprocess.run(
        [program("rodsim"), "view", "--trajectory", str(trajectory), "--summary",
         str(tmp_path / "s.json"), "--out", str(tmp_path / "page.html")],
        capture_output=True, text=True)
    result = view(tmp_path / "t.json")
    # rodsim view checks the trajectory and summary before it makes the page; a rodsim built
    # without the viewer (no node_modules) stops only then, so reaching that error means the
    # files passed the checks.
    if result.returncode != 0:
        assert "built without the viewer" in result.stderr, result.stderr
    else:
        assert (tmp_path / "page.html").stat().st_size > 0
    broken = json.loads((tmp_path / "t.json").read_text())
    del broken["frames"][3]["positions"]
    (tmp_path / "broken.json").write_text(json.dumps(broken))
    result = view(tmp_path / "broken.json")
    assert result.returncode == 1 and "broken.json" in result.stderr
    assert "built without the viewer" not in result.stderr
