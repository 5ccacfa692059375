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


def test_torch_and_cpp_agree_on_a_shipped_model():
    net = pytorch.load(MODEL)
    cpp = ws.GraphNetwork.load(str(MODEL))
    graph = random_graph(net.config, 30, 5, positive=(3, 4))  # E, G are log10 features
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
