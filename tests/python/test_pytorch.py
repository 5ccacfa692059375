"""PyTorch interop: warmstart.pytorch.GraphNetwork is gnn/'s architecture (same outputs as the C++
inference to float precision on random graphs and architectures and on a shipped model), the
model file goes both ways (C++ model -> torch -> file is bit-identical), a model trained in
PyTorch runs in rodsim, and architectures gnn/ cannot run are refused with the reason."""
import json
import subprocess

import numpy as np
import pytest

torch = pytest.importorskip("torch")

import warmstart as ws
from warmstart import pytorch
from conftest import SOURCE_DIR, program

MODEL = SOURCE_DIR / "models" / "bending.json"
# float32 inference in two libraries: the GEMMs sum in different orders (Eigen's kernels against
# torch's), so outputs agree to a few float32 ulps of the largest activations, not bit for bit.
PARITY_TOLERANCE = 2e-5

ARCHITECTURES = [
    {},
    {"aggregation": "mean"},
    {"residual": False},
    {"num_mlp_layers": 1},
    {"num_mlp_layers": 3, "hidden_width": 16, "latent_size": 8},
    {"num_blocks": 0},
    {"node_output_size": 0},
    {"edge_output_size": 0},
    {"hidden_activation": "tanh", "latent_activation": "sigmoid", "output_activation": "identity"},
]


def random_graph(config, num_nodes, seed, positive=()):
    rng = np.random.default_rng(seed)
    num_edges = 2 * num_nodes
    nodes = rng.standard_normal((num_nodes, config["node_input_size"])).astype(np.float32)
    edges = rng.standard_normal((num_edges, config["edge_input_size"])).astype(np.float32)
    for column in positive:
        edges[:, column] = np.abs(edges[:, column]) * 1e5 + 1.0
    senders = rng.integers(0, num_nodes, num_edges)
    receivers = rng.integers(0, num_nodes, num_edges)
    return nodes, edges, senders, receivers


def torch_predict(net, graph):
    with torch.no_grad():
        nodes, edges = net(*(torch.as_tensor(a) for a in graph))
    return nodes.numpy(), edges.numpy()


def assert_close(torch_outputs, cpp_outputs):
    for ours, theirs in zip(torch_outputs, cpp_outputs):
        assert ours.shape == theirs.shape
        scale = max(1.0, float(np.abs(theirs).max(initial=0.0)))
        assert np.abs(ours - theirs).max(initial=0.0) <= PARITY_TOLERANCE * scale


def randomised(net, seed):
    """Random weights (scaled by 1/sqrt(fan in), so that activations stay of order one through the
    blocks, as in a trained network) and a random normaliser, so that every part of the file
    matters."""
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for parameter in net.parameters():
            scale = 1.0 / parameter.shape[1] ** 0.5 if parameter.dim() == 2 else 0.1
            parameter.copy_(scale * torch.randn(parameter.shape, generator=generator))
        for kind in ("node", "edge"):
            mean = getattr(net, f"{kind}_input_mean")
            mean.copy_(torch.randn(mean.shape, generator=generator, dtype=torch.float64))
            std = getattr(net, f"{kind}_input_std")
            std.copy_(0.5 + torch.rand(std.shape, generator=generator, dtype=torch.float64))
            norms = getattr(net, f"{kind}_output_norms")
            norms.copy_(0.1 + torch.rand(norms.shape, generator=generator, dtype=torch.float64))
    return net


@pytest.mark.parametrize("change", ARCHITECTURES, ids=lambda c: ",".join(f"{k}={v}" for k, v in c.items()) or "paper")
def test_torch_and_cpp_agree_on_random_graphs(tmp_path, change):
    config = dict(pytorch.paper_config(7, 5, 3, 4), **change)
    net = randomised(pytorch.GraphNetwork(config), seed=11)
    path = tmp_path / "model.json"
    pytorch.save(net, path, metadata={"test": "parity"})
    cpp = ws.GraphNetwork.load(str(path))
    assert cpp.config["num_blocks"] == config["num_blocks"]
    for num_nodes, seed in ((1, 1), (13, 2), (300, 3)):  # 300 nodes: beyond one 256-column chunk
        graph = random_graph(config, num_nodes, seed)
        assert_close(torch_predict(net, graph), cpp.predict(*graph))


def graph_like_the_training_data(net, num_nodes, seed):
    """A random graph whose features are drawn per feature from the model's own normaliser
    (mean + std * N(0, 1), in log10 for the log10 features), as the rods it was trained on give
    them; standard normal features instead standardise to values of 1e5 on features whose std is
    small, and drive the latents to 6e7, where float32 rounding is no longer a few ulps of O(1)."""
    rng = np.random.default_rng(seed)
    nodes, edges, senders, receivers = random_graph(net.config, num_nodes, seed)
    for kind, features in (("node", nodes), ("edge", edges)):
        mean = getattr(net, f"{kind}_input_mean").numpy()
        std = getattr(net, f"{kind}_input_std").numpy()
        log10 = getattr(net, f"{kind}_input_log10").numpy()
        values = mean + std * rng.standard_normal(features.shape)
        features[:] = np.where(log10, 10.0 ** values, values).astype(np.float32)
    return nodes, edges, senders, receivers


def test_torch_and_cpp_agree_on_a_shipped_model():
    net = pytorch.load(MODEL)
    cpp = ws.GraphNetwork.load(str(MODEL))
    graph = graph_like_the_training_data(net, 30, 5)
    assert_close(torch_predict(net, graph), cpp.predict(*graph))


def test_a_cpp_model_round_trips_through_torch_bit_for_bit(tmp_path):
    original = json.loads(MODEL.read_text())
    path = tmp_path / "again.json"
    pytorch.save(pytorch.load(MODEL), path)
    again = json.loads(path.read_text())
    for key in ("architecture", "normalizer", "weights", "metadata"):
        assert again[key] == original[key], key
    graph = random_graph(original["architecture"], 20, 9, positive=(3, 4))
    first = ws.GraphNetwork.load(str(MODEL)).predict(*graph)
    second = ws.GraphNetwork.load(str(path)).predict(*graph)
    assert all(np.array_equal(a, b) for a, b in zip(first, second))


def test_a_model_fine_tuned_in_torch_runs_in_rodsim(tmp_path):
    net = pytorch.load(MODEL)
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)
    graph = [torch.as_tensor(a) for a in random_graph(net.config, 30, 4, positive=(3, 4))]
    for _ in range(5):
        optimizer.zero_grad()
        nodes, edges = net(*graph)
        loss = (edges ** 2).mean() + (nodes ** 2).mean()
        loss.backward()
        optimizer.step()
    path = tmp_path / "tuned.json"
    pytorch.save(net, path)
    result = subprocess.run([program("rodsim"), "simulate", "--scene",
                             str(SOURCE_DIR / "scenes" / "bending_rod.json"), "--steps", "5",
                             "--model", str(path), "--summary", str(tmp_path / "s.json"),
                             "--quiet"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert json.loads((tmp_path / "s.json").read_text())["warm_start"].startswith("learned(rod)")
    sim = ws.rod.Simulator(SOURCE_DIR / "scenes" / "bending_rod.json", model=str(path))
    assert sim.step().finite


def test_architectures_gnn_cannot_run_are_refused_with_the_reason(tmp_path):
    with pytest.raises(pytorch.UnsupportedArchitecture, match='hidden_activation: "gelu" is not supported'):
        pytorch.GraphNetwork(dict(pytorch.paper_config(3, 2, 1, 1), hidden_activation="gelu"))
    with pytest.raises(pytorch.UnsupportedArchitecture, match="aggregation"):
        pytorch.GraphNetwork(dict(pytorch.paper_config(3, 2, 1, 1), aggregation="max"))
    with pytest.raises(pytorch.UnsupportedArchitecture, match="gnn/ has no attention"):
        pytorch.GraphNetwork(dict(pytorch.paper_config(3, 2, 1, 1), attention=True))
    net = pytorch.GraphNetwork(pytorch.paper_config(3, 2, 1, 1))
    net.node_encoder.layers.append(torch.nn.Linear(32, 32))  # a layer gnn/ does not have
    with pytest.raises(pytorch.UnsupportedArchitecture, match="extra node_encoder.layers.2"):
        pytorch.save(net, tmp_path / "x.json")
    with pytest.raises(pytorch.UnsupportedArchitecture, match="only warmstart.pytorch.GraphNetwork"):
        pytorch.save(torch.nn.Linear(3, 3), tmp_path / "x.json")
    net = pytorch.GraphNetwork(pytorch.paper_config(3, 2, 1, 1))
    with torch.no_grad():
        net.node_encoder.layers[0].weight[0, 0] = float("nan")
    with pytest.raises(pytorch.UnsupportedArchitecture, match="not finite"):
        pytorch.save(net, tmp_path / "x.json")
    assert not (tmp_path / "x.json").exists()


def test_a_file_gnn_refuses_is_refused_with_the_cpp_message(tmp_path):
    model = json.loads(MODEL.read_text())
    model["weights"]["blocks"][0]["edge_mlp"][0]["weight"][0].pop()
    path = tmp_path / "cut.json"
    path.write_text(json.dumps(model))
    with pytest.raises(ValueError, match=r"cut.json: weights.blocks\[0\].edge_mlp\[0\].weight"):
        pytorch.load(path)


# The multilevel network (graph U-Net, format version 2). Float32 rounding is relative to the
# values rounded, and sum aggregation with random weights grows the latents on the coarse levels
# (to 1e5 on the random multigraph, whose coarse levels are dense: 84 nodes with 654 edges three
# levels down; to 4e6 on the grid) before the tanh decoders bring them back to O(1). The tolerance
# is therefore relative to the largest latent of the pass (measured in torch): float32 ulps
# (1.2e-7) of it, accumulated over the up to 16 blocks in sequence of a 7-level pass. Measured: at
# most 4.3e-7 (the 20x15 grid), 1e-7 to 2e-7 on the other graphs.
MULTILEVEL_PARITY_TOLERANCE = 2e-6

MULTILEVEL_ARCHITECTURES = [
    {},
    {"aggregation": "mean"},
    {"residual": False},
    {"num_mlp_layers": 1},
    {"num_mlp_layers": 3, "hidden_width": 16, "latent_size": 8},
    {"num_blocks": 0},
    {"num_level_blocks": 2},
    {"max_num_levels": 2, "min_coarse_nodes": 2},
    {"node_output_size": 0},
    {"edge_output_size": 0},
]


def chain_graph(config, num_nodes, seed):
    """A chain with one edge per joint (the rod's convention: messages flow one way)."""
    rng = np.random.default_rng(seed)
    nodes = rng.standard_normal((num_nodes, config["node_input_size"])).astype(np.float32)
    edges = rng.standard_normal((num_nodes - 1, config["edge_input_size"])).astype(np.float32)
    return nodes, edges, np.arange(num_nodes - 1), np.arange(1, num_nodes)


def grid_graph(config, width, height, seed):
    """A width x height grid with edges both ways between neighbours."""
    rng = np.random.default_rng(seed)
    index = np.arange(width * height).reshape(height, width)
    pairs = np.concatenate([np.stack([index[:, :-1].ravel(), index[:, 1:].ravel()], 1),
                            np.stack([index[:-1, :].ravel(), index[1:, :].ravel()], 1)])
    senders = np.concatenate([pairs[:, 0], pairs[:, 1]])
    receivers = np.concatenate([pairs[:, 1], pairs[:, 0]])
    nodes = rng.standard_normal((width * height, config["node_input_size"])).astype(np.float32)
    edges = rng.standard_normal((senders.size, config["edge_input_size"])).astype(np.float32)
    return nodes, edges, senders, receivers


def latent_scale(net, graph):
    """The largest magnitude any MLP of `net` (encoders, blocks, prolongation) outputs on `graph`."""
    largest = [1.0]
    record = lambda module, inputs, output: largest.append(float(output.abs().max())
                                                           if output.numel() else 0.0)
    hooks = [module.register_forward_hook(record) for module in net.modules()
             if isinstance(module, pytorch.Mlp)]
    torch_predict(net, graph)
    for hook in hooks:
        hook.remove()
    return max(largest)


def assert_multilevel_parity(net, cpp, graph):
    """torch and C++ outputs agree to MULTILEVEL_PARITY_TOLERANCE of the pass's largest value."""
    scale = latent_scale(net, graph)
    for ours, theirs in zip(torch_predict(net, graph), cpp.predict(*graph)):
        assert ours.shape == theirs.shape
        scale = max(scale, float(np.abs(theirs).max(initial=0.0)))
        assert np.abs(ours - theirs).max(initial=0.0) <= MULTILEVEL_PARITY_TOLERANCE * scale


def test_the_hierarchy_is_the_cpp_one():
    # docs/gnn.md: a 100-node chain coarsens 100 -> 50 -> 25 -> 13 -> 7 -> 4.
    levels = ws.build_graph_hierarchy(100, np.arange(99), np.arange(1, 100), 32)
    assert [level["num_nodes"] for level in levels] == [50, 25, 13, 7, 4]
    first = levels[0]
    assert np.array_equal(first["parent"], np.arange(100) // 2)
    assert np.array_equal(first["num_children"], np.full(50, 2))
    # Coarse edges in pairs, both ways; the edge inside a pair belongs to no coarse pair.
    assert np.array_equal(first["senders"][0::2], first["receivers"][1::2])
    assert np.array_equal(first["edge_pair"][0::2], np.full(50, -1))
    assert np.array_equal(first["pair_size"], np.ones(49))
    assert ws.build_graph_hierarchy(100, np.arange(99), np.arange(1, 100), 2)[1]["num_nodes"] == 25
    net = pytorch.GraphNetwork(pytorch.multilevel_config(pytorch.paper_config(3, 2, 1, 1)))
    cached = net.hierarchy(100, np.arange(99), np.arange(1, 100))
    assert cached.depth == 5 and net.hierarchy(100, np.arange(99), np.arange(1, 100)) is cached
    with pytest.raises(ValueError, match=r"receivers\[3\] = 9 is not a node of a graph of 9 nodes"):
        ws.build_graph_hierarchy(9, np.arange(8), np.array([1, 2, 3, 9, 5, 6, 7, 8]), 4)
    with pytest.raises(ValueError,
                       match=r"max_num_levels = 33 outside the allowed range \[0, 32\]"):
        ws.build_graph_hierarchy(9, np.arange(8), np.arange(1, 9), 33)


@pytest.mark.parametrize("change", MULTILEVEL_ARCHITECTURES,
                         ids=lambda c: ",".join(f"{k}={v}" for k, v in c.items()) or "paper")
def test_the_multilevel_network_agrees_with_cpp(tmp_path, change):
    config = dict(pytorch.multilevel_config(pytorch.paper_config(7, 5, 3, 4)), num_blocks=1)
    config.update(change)
    net = randomised(pytorch.GraphNetwork(config), seed=12)
    path = tmp_path / "model.json"
    pytorch.save(net, path)
    assert json.loads(path.read_text())["format_version"] == 2
    cpp = ws.GraphNetwork.load(str(path))
    for key in pytorch.MULTILEVEL_DEFAULTS:
        assert cpp.config[key] == pytorch.level_option(config, key)
    graphs = [random_graph(config, 1, 1), random_graph(config, 13, 2),
              random_graph(config, 300, 3),  # random multigraph with self-loops, beyond a chunk
              chain_graph(config, 700, 4),   # 7 levels
              grid_graph(config, 20, 15, 5)]
    for graph in graphs:
        assert_multilevel_parity(net, cpp, graph)


def test_the_coarse_levels_carry_information_along_the_whole_chain():
    # As gnn_graph_network_test: a change at one end of a 65-node chain reaches the other end
    # with the coarse levels (in torch as in C++), and not with one block alone.
    config = dict(pytorch.multilevel_config(pytorch.paper_config(3, 2, 2, 0)), num_blocks=1)
    for levels, reaches in ((32, True), (0, False)):
        net = randomised(pytorch.GraphNetwork(dict(config, max_num_levels=levels)), seed=3)
        graph = list(chain_graph(config, 65, 6))
        before = torch_predict(net, graph)[0][-1]
        graph[0] = graph[0].copy()
        graph[0][0] += 1.0
        after = torch_predict(net, graph)[0][-1]
        assert (not np.array_equal(before, after)) == reaches


@pytest.fixture(scope="module")
def multilevel_training_data(tmp_path_factory):
    """rodsim generate's bending-rod samples (rod graphs of 10 to 55 segments)."""
    data = tmp_path_factory.mktemp("multilevel") / "data.bin"
    subprocess.run([program("rodsim"), "generate", "--scenario", "bending_rod", "--trajectories",
                    "2", "--steps", "4", "--seed", "3", "--out", str(data), "--quiet"],
                   check=True, capture_output=True)
    return data


@pytest.fixture(scope="module")
def trained_multilevel_model(multilevel_training_data):
    """A multilevel model trained tiny by `rodsim train --levels` (none is shipped)."""
    data = multilevel_training_data
    model = data.parent / "multilevel.json"
    subprocess.run([program("rodsim"), "train", "--data", str(data), "--validation", str(data),
                    "--levels", "32", "--blocks", "1", "--width", "16", "--epochs", "2", "--seed",
                    "1", "--out", str(model), "--quiet"], check=True, capture_output=True)
    return model


def test_a_cpp_trained_multilevel_model_agrees_and_round_trips_bit_for_bit(
        tmp_path, trained_multilevel_model, multilevel_training_data):
    original = json.loads(trained_multilevel_model.read_text())
    assert original["format_version"] == 2
    net = pytorch.load(trained_multilevel_model)
    assert net.is_multilevel and net.config["max_num_levels"] == 32
    cpp = ws.GraphNetwork.load(str(trained_multilevel_model))
    samples = ws.rod.load_dataset(str(multilevel_training_data))["samples"]
    for sample in samples[::3]:  # the rod graphs the model was trained on
        graph = [sample[key] for key in ("node_features", "edge_features", "senders",
                                         "receivers")]
        assert net.hierarchy(graph[0].shape[0], graph[2], graph[3]).depth >= 2
        assert_multilevel_parity(net, cpp, graph)
    path = tmp_path / "again.json"
    pytorch.save(net, path)
    again = json.loads(path.read_text())
    for key in ("format_version", "architecture", "normalizer", "weights", "metadata"):
        assert again[key] == original[key], key


def test_a_multilevel_model_fine_tuned_in_torch_runs_in_rodsim(tmp_path, trained_multilevel_model):
    net = pytorch.load(trained_multilevel_model).double()
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)
    graph = list(chain_graph(net.config, 30, 7))
    graph[1][:, 3:5] = 1e5
    graph = [torch.as_tensor(a) for a in graph]
    hierarchy = net.hierarchy(30, graph[2], graph[3])
    for _ in range(3):
        optimizer.zero_grad()
        nodes, edges = net(*graph, hierarchy=hierarchy)
        loss = (edges ** 2).mean() + (nodes ** 2).mean()
        loss.backward()
        optimizer.step()
    assert all(p.grad is not None and bool(p.grad.abs().sum() > 0)
               for p in net.prolongation.parameters())
    path = tmp_path / "tuned.json"
    pytorch.save(net, path)
    result = subprocess.run([program("rodsim"), "simulate", "--scene",
                             str(SOURCE_DIR / "scenes" / "bending_rod.json"), "--steps", "3",
                             "--model", str(path), "--quiet"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def test_multilevel_architectures_gnn_cannot_run_are_refused_with_the_reason(tmp_path):
    paper = pytorch.paper_config(3, 2, 1, 1)
    with pytest.raises(pytorch.UnsupportedArchitecture,
                       match=r"architecture.max_num_levels: 40 must be an integer in \[0, 32\]"):
        pytorch.GraphNetwork(pytorch.multilevel_config(paper, max_num_levels=40))
    with pytest.raises(pytorch.UnsupportedArchitecture, match="architecture.num_level_blocks: 0"):
        pytorch.GraphNetwork(pytorch.multilevel_config(paper, num_level_blocks=0))
    net = pytorch.GraphNetwork(pytorch.multilevel_config(paper))
    net.up_blocks.append(net.up_blocks[0])  # a second up block the config does not have
    with pytest.raises(pytorch.UnsupportedArchitecture, match="extra up_blocks.1"):
        pytorch.save(net, tmp_path / "x.json")
    net = pytorch.GraphNetwork(pytorch.multilevel_config(paper))
    del net.prolongation
    with pytest.raises(pytorch.UnsupportedArchitecture, match="missing prolongation.layers.0"):
        pytorch.save(net, tmp_path / "x.json")
    assert not (tmp_path / "x.json").exists()
    # A single-level network is still written as version 1, without the multilevel keys.
    model = pytorch.to_json(pytorch.GraphNetwork(dict(paper, max_num_levels=0)))
    assert model["format_version"] == 1 and "max_num_levels" not in model["architecture"]
    assert "coarse_blocks" not in model["weights"]


def test_a_multilevel_file_gnn_refuses_is_refused_with_the_cpp_message(tmp_path):
    net = pytorch.GraphNetwork(pytorch.multilevel_config(pytorch.paper_config(3, 2, 1, 1)))
    model = pytorch.to_json(net)
    model["weights"]["coarse_blocks"].append(model["weights"]["coarse_blocks"][0])
    path = tmp_path / "extra.json"
    path.write_text(json.dumps(model))
    with pytest.raises(ValueError, match=r"extra.json: weights.coarse_blocks: expected an array of "
                                         r"1 blocks \(architecture.num_level_blocks\)"):
        pytorch.load(path)


def test_an_export_the_cpp_loader_refuses_is_refused_with_its_message(tmp_path):
    # A lone surrogate is a Python str but not JSON text: json.dump escapes it, gnn/'s parser
    # rejects the escape. save reads every export back with the C++ loader before it is in place.
    net = pytorch.GraphNetwork(pytorch.multilevel_config(pytorch.paper_config(3, 2, 1, 1)))
    path = tmp_path / "m.json"
    with pytest.raises(pytorch.UnsupportedArchitecture,
                       match=r"gnn/ cannot read the export: .*m.json: not valid JSON"):
        pytorch.save(net, path, metadata={"note": "\ud800"})
    assert list(tmp_path.iterdir()) == []
