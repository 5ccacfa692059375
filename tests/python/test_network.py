"""The graph network of gnn/ from Python: model files load (or are refused with the file's
problem), inference runs on numpy graphs, and the learned warm start feeds the network's guess
through the safeguard."""
import numpy as np
import pytest

import warmstart as ws
from conftest import SOURCE_DIR

MODEL = SOURCE_DIR / "models" / "bending.json"


def random_graph(config, num_nodes=12, seed=3):
    rng = np.random.default_rng(seed)
    senders = np.arange(num_nodes - 1)
    receivers = senders + 1
    nodes = rng.standard_normal((num_nodes, config["node_input_size"])).astype(np.float32)
    edges = rng.standard_normal((num_nodes - 1, config["edge_input_size"])).astype(np.float32)
    edges[:, 3:5] = 1e5 * (1.0 + np.abs(edges[:, 3:5]))  # the model's log10 features (E, G in Pa)
    return nodes, edges, senders, receivers


def test_a_shipped_model_loads_with_its_architecture_and_metadata():
    network = ws.GraphNetwork.load(str(MODEL))
    assert network.config["node_input_size"] == 14 and network.config["edge_output_size"] == 6
    assert "rod_encoding" in network.metadata


def test_inference_is_deterministic_and_shaped_per_node_and_edge():
    network = ws.GraphNetwork.load(str(MODEL))
    graph = random_graph(network.config)
    nodes_out, edges_out = network.predict(*graph)
    assert nodes_out.shape == (12, 6) and edges_out.shape == (11, 6)
    assert nodes_out.dtype == np.float32 and np.isfinite(nodes_out).all()
    again = network.predict(*graph)
    assert np.array_equal(again[0], nodes_out) and np.array_equal(again[1], edges_out)


def test_bad_graphs_and_files_are_refused_with_the_reason(tmp_path):
    network = ws.GraphNetwork.load(str(MODEL))
    nodes, edges, senders, receivers = random_graph(network.config)
    with pytest.raises(ValueError):
        network.predict(nodes[:, :5], edges, senders, receivers)
    with pytest.raises(ValueError):
        network.predict(nodes, edges, senders, receivers + 100)
    with pytest.raises(TypeError, match="senders"):
        network.predict(nodes, edges, senders.astype(float), receivers)
    broken = tmp_path / "broken.json"
    broken.write_text("{\"format\": 1")
    with pytest.raises(ValueError, match="broken.json"):
        ws.GraphNetwork.load(str(broken))


def chain_encoding(config):
    """A toy encoding of a tridiagonal system as a chain graph with the network's feature sizes:
    the plumbing, not a trained encoding."""
    def encode(A, b):
        n = b.size
        nodes = np.zeros((n, config["node_input_size"]), dtype=np.float32)
        nodes[:, 0] = b
        nodes[:, 1] = A.diagonal()
        edges = np.zeros((n - 1, config["edge_input_size"]), dtype=np.float32)
        edges[:, 0] = A.diagonal(1)
        edges[:, 3:5] = 1e5  # the model's log10-scaled features must be > 0
        return nodes, edges, np.arange(n - 1), np.arange(1, n)
    return encode


def test_the_learned_warm_start_uses_the_network_through_the_safeguard(systems):
    network = ws.GraphNetwork.load(str(MODEL))
    encode = chain_encoding(network.config)
    decode = lambda nodes_out, edges_out, A, b: nodes_out[:, 0].astype(np.float64)
    learned = ws.LearnedWarmStart(network, encode, decode, name="chain")
    assert learned.name == "learned(chain)"
    A, b = systems[0]
    guess, status = learned.predict(A, b)
    expected = network.predict(*encode(A, b))[0][:, 0].astype(np.float64)
    assert status == "accepted" and np.array_equal(guess, expected)
    # Whatever the network says, the solve converges; with scaling it is never worse than zero.
    scaled = ws.LearnedWarmStart(network, encode, decode, energy_optimal_scaling=True)
    x, summary = ws.ConjugateGradient().solve(A, b, warm_start=scaled, relative_tolerance=1e-8)
    assert summary.converged and summary.warm_start == "learned(python)"
    assert summary.guess_status in ("scaled", "rejected_non_positive_energy")


def test_a_graph_the_network_does_not_fit_gives_the_zero_guess(systems):
    network = ws.GraphNetwork.load(str(MODEL))
    wrong = lambda A, b: (np.zeros((b.size, 3), np.float32), np.zeros((b.size - 1, 5), np.float32),
                          np.arange(b.size - 1), np.arange(1, b.size))
    learned = ws.LearnedWarmStart(network, wrong)
    A, b = systems[0]
    guess, status = learned.predict(A, b)
    assert not guess.any()
    x, summary = ws.ConjugateGradient().solve(A, b, warm_start=learned)
    assert summary.converged
