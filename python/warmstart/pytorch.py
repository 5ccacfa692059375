"""The graph network of gnn/ as a PyTorch module, with the project's JSON model format both ways:
a model trained in PyTorch runs in `rodsim simulate --model` and in the C++ warm starts, and a
C++-trained model can be fine-tuned in PyTorch. Single-level and multilevel networks (format
versions 1 and 2). Needs torch (Debian: python3-torch).

The architecture is exactly gnn/'s encode-process-decode (docs/gnn.md, "Architecture"):

    standardise   x' = ((log10 x if flagged else x) - mean) / std   per input feature
    encode        V = MLP_node_enc(x'_v), E = MLP_edge_enc(x'_e)
    M blocks      E' = MLP_edge([E; V_sender; V_receiver]); A_i = sum (or mean) of E'_j, j -> i
                  V' = MLP_node([V; A]);  E += E', V += V' (residual) or E = E', V = V'
    decode        y_v = act_out(MLP_node_dec(V)) * node_norms, y_e likewise with the edges

Every MLP is num_mlp_layers Linear layers (input -> hidden_width -> ... -> output), the hidden
activation after each hidden layer, the latent activation after the last layer of encoders and
blocks, the output activation after the decoders'.

With max_num_levels > 0 it is gnn/'s multilevel network (docs/gnn.md, "The multilevel network"):
after the num_blocks blocks the graph is coarsened by the C++ library's own heavy-edge matching
(warmstart.build_graph_hierarchy, the same levels the C++ inference uses, cached per structure):

    down, k = 1..D   V_k = mean of V_{k-1} over each coarse node's members, E_k (both edges of a
                     pair) = mean of the E_{k-1} merged into the pair; num_level_blocks coarse
                     blocks
    up, k = D..1     V_{k-1} += MLP_prolongation([V_{k-1}; V_k(parent)]); num_level_blocks up blocks
                     on level k-1 with its edges as they were before going down

with one set of coarse blocks, up blocks and prolongation shared by every level.

Features are one row per node or edge (PyTorch's convention; the C++ library stores columns).
The normaliser is a set of buffers, not parameters: training changes the weights only, as gnn's
trainer does after fitting it.

    from warmstart import pytorch
    net = pytorch.load("models/bending.json")          # a torch.nn.Module
    node_out, edge_out = net(nodes, edges, senders, receivers)
    pytorch.save(net, "fine_tuned.json", metadata={"command": "..."})
"""
import json
import os

import numpy as np
import torch

FORMAT = "warmstart-gnn-model"
FORMAT_VERSION = 1             # a single-level network's file, as gnn/ writes it
MULTILEVEL_FORMAT_VERSION = 2  # the multilevel network's
MAX_NUM_LEVELS = 32            # gnn::kMaxNumLevels
ACTIVATIONS = {
    "identity": lambda x: x,
    "relu": torch.relu,
    "tanh": torch.tanh,
    "sigmoid": torch.sigmoid,
}
AGGREGATIONS = ("sum", "mean")
CONFIG_KEYS = ("node_input_size", "edge_input_size", "node_output_size", "edge_output_size",
               "latent_size", "hidden_width", "num_mlp_layers", "num_blocks", "hidden_activation",
               "latent_activation", "output_activation", "aggregation", "residual")
# The multilevel keys (format version 2), optional in a config: absent means these defaults, as
# GraphNetworkConfig's, and max_num_levels 0 is the single-level network.
MULTILEVEL_DEFAULTS = {"max_num_levels": 0, "min_coarse_nodes": 4, "num_level_blocks": 1}


class UnsupportedArchitecture(ValueError):
    """The module or configuration has something gnn/ cannot run (the message says what)."""


def paper_config(node_input_size, edge_input_size, node_output_size, edge_output_size):
    """The paper's best trade-off, as GraphNetworkConfig::Paper: 3 blocks, 2 layers, width 32."""
    return {"node_input_size": node_input_size, "edge_input_size": edge_input_size,
            "node_output_size": node_output_size, "edge_output_size": edge_output_size,
            "latent_size": 32, "hidden_width": 32, "num_mlp_layers": 2, "num_blocks": 3,
            "hidden_activation": "relu", "latent_activation": "identity",
            "output_activation": "tanh", "aggregation": "sum", "residual": True}


def multilevel_config(config, max_num_levels=MAX_NUM_LEVELS, num_level_blocks=1,
                      min_coarse_nodes=4):
    """`config` (e.g. paper_config(...)) as a multilevel network, as `rodsim train --levels N
    --level-blocks K --min-coarse-nodes C` makes it."""
    return dict(config, max_num_levels=max_num_levels, num_level_blocks=num_level_blocks,
                min_coarse_nodes=min_coarse_nodes)


def level_option(config, key):
    """A multilevel key of `config`, or its default when absent."""
    return config.get(key, MULTILEVEL_DEFAULTS[key])


def check_config(config):
    """Raises UnsupportedArchitecture naming the key unless gnn/ supports `config`."""
    missing = [key for key in CONFIG_KEYS if key not in config]
    if missing:
        raise UnsupportedArchitecture(f"architecture: missing {', '.join(missing)}")
    known = CONFIG_KEYS + tuple(MULTILEVEL_DEFAULTS)
    unknown = sorted(set(config) - set(known))
    if unknown:
        raise UnsupportedArchitecture(
            f"architecture: gnn/ has no {', '.join(unknown)} (it supports {', '.join(known)})")
    # The ranges of GraphNetworkConfig::IsValid (the upper limits only catch corrupted files).
    max_size, max_count = 1 << 16, 1024
    ranges = {"node_input_size": (1, max_size), "edge_input_size": (1, max_size),
              "node_output_size": (0, max_size), "edge_output_size": (0, max_size),
              "latent_size": (1, max_size), "hidden_width": (1, max_size),
              "num_mlp_layers": (1, max_count), "num_blocks": (0, max_count),
              "max_num_levels": (0, MAX_NUM_LEVELS), "min_coarse_nodes": (1, 1 << 30),
              "num_level_blocks": (1, max_count)}
    for key, (low, high) in ranges.items():
        value = config[key] if key in CONFIG_KEYS else level_option(config, key)
        if not isinstance(value, int) or isinstance(value, bool) or not low <= value <= high:
            raise UnsupportedArchitecture(
                f"architecture.{key}: {value!r} must be an integer in [{low}, {high}]")
    for key in ("hidden_activation", "latent_activation", "output_activation"):
        if config[key] not in ACTIVATIONS:
            raise UnsupportedArchitecture(
                f"architecture.{key}: \"{config[key]}\" is not supported by gnn/ "
                f"(allowed: {', '.join(ACTIVATIONS)})")
    if config["aggregation"] not in AGGREGATIONS:
        raise UnsupportedArchitecture(
            f"architecture.aggregation: \"{config['aggregation']}\" is not supported by gnn/ "
            f"(allowed: {', '.join(AGGREGATIONS)})")
    if not isinstance(config["residual"], bool):
        raise UnsupportedArchitecture("architecture.residual: must be true or false")


class Mlp(torch.nn.Module):
    """num_layers Linear layers, `hidden` after each but the last, `last` after the last."""

    def __init__(self, sizes, hidden, last):
        super().__init__()
        self.layers = torch.nn.ModuleList(
            torch.nn.Linear(a, b) for a, b in zip(sizes[:-1], sizes[1:]))
        self.hidden, self.last = hidden, last

    def forward(self, x):
        for i, layer in enumerate(self.layers):
            x = layer(x)
            x = ACTIVATIONS[self.last if i == len(self.layers) - 1 else self.hidden](x)
        return x


def _block_module(sizes, l, hidden, latent):
    block = torch.nn.Module()
    block.edge_mlp = Mlp(sizes(3 * l, l), hidden, latent)
    block.node_mlp = Mlp(sizes(2 * l, l), hidden, latent)
    return block


def _index_array(indices):
    """Node indices (a tensor, array or list) as a contiguous int64 numpy array."""
    if isinstance(indices, torch.Tensor):
        indices = indices.detach().cpu().numpy()
    return np.ascontiguousarray(indices, dtype=np.int64)


def _inverse_in_degree(receivers, num_nodes, dtype):
    """1 / in-degree per node, 0 without incoming edges (as the C++ mean aggregation)."""
    degree = torch.zeros(num_nodes, dtype=dtype).index_add_(
        0, receivers, torch.ones(receivers.shape[0], dtype=dtype))
    return torch.where(degree > 0, 1.0 / degree.clamp(min=1), torch.zeros_like(degree))


class GraphHierarchy:
    """The coarse levels of one graph structure as torch index tensors: gnn::BuildGraphHierarchy's
    levels (warmstart.build_graph_hierarchy), ready for the multilevel forward pass. Build one per
    structure and pass it to GraphNetwork.forward to train on many graphs; the module also caches
    the last one itself."""

    def __init__(self, num_nodes, senders, receivers, max_num_levels, min_coarse_nodes=4):
        from . import _core
        self.num_nodes = int(num_nodes)
        self.levels = []
        levels = _core.build_graph_hierarchy(num_nodes, _index_array(senders),
                                             _index_array(receivers), max_num_levels,
                                             min_coarse_nodes)
        for level in levels:
            edge_pair = torch.as_tensor(level["edge_pair"])
            merged = torch.nonzero(edge_pair >= 0).flatten()
            self.levels.append({
                "num_nodes": level["num_nodes"],
                "parent": torch.as_tensor(level["parent"]),
                "num_children": torch.as_tensor(level["num_children"]),
                "senders": torch.as_tensor(level["senders"]),
                "receivers": torch.as_tensor(level["receivers"]),
                "merged_edges": merged,              # finer edges between two coarse nodes
                "merged_pairs": edge_pair[merged],   # and the pair each goes to
                "pair_size": torch.as_tensor(level["pair_size"]),
            })

    @property
    def depth(self):
        return len(self.levels)


class GraphNetwork(torch.nn.Module):
    """gnn/'s GraphNetwork in PyTorch (float32 by default; .double() for training in double),
    single-level or multilevel (max_num_levels > 0)."""

    def __init__(self, config, seed=None):
        super().__init__()
        check_config(config)
        self.config = dict(config)
        c = self.config
        l, width, layers = c["latent_size"], c["hidden_width"], c["num_mlp_layers"]
        sizes = lambda first, last: [first] + [width] * (layers - 1) + [last]
        hidden, latent, out = c["hidden_activation"], c["latent_activation"], c["output_activation"]
        if seed is not None:
            torch.manual_seed(seed)
        self.node_encoder = Mlp(sizes(c["node_input_size"], l), hidden, latent)
        self.edge_encoder = Mlp(sizes(c["edge_input_size"], l), hidden, latent)
        self.blocks = torch.nn.ModuleList(
            _block_module(sizes, l, hidden, latent) for _ in range(c["num_blocks"]))
        self.node_decoder = (Mlp(sizes(l, c["node_output_size"]), hidden, out)
                             if c["node_output_size"] > 0 else None)
        self.edge_decoder = (Mlp(sizes(l, c["edge_output_size"]), hidden, out)
                             if c["edge_output_size"] > 0 else None)
        # The multilevel groups, after the others as in gnn/'s parameter order; absent (not
        # empty) for a single-level network, whose state_dict stays what it was.
        if self.is_multilevel:
            level_blocks = level_option(c, "num_level_blocks")
            self.coarse_blocks = torch.nn.ModuleList(
                _block_module(sizes, l, hidden, latent) for _ in range(level_blocks))
            self.prolongation = Mlp(sizes(2 * l, l), hidden, latent)
            self.up_blocks = torch.nn.ModuleList(
                _block_module(sizes, l, hidden, latent) for _ in range(level_blocks))
        self._hierarchy_cache = None  # (key, GraphHierarchy) of the last structure seen
        # The identity normaliser, as GraphNetwork::CreateRandom. In double, as the model file
        # and the C++ normaliser keep it (forward rounds it as the C++ inference does); avoid
        # .float() on the module, which would round these buffers too.
        for kind in ("node", "edge"):
            d = c[f"{kind}_input_size"]
            self.register_buffer(f"{kind}_input_log10", torch.zeros(d, dtype=torch.bool))
            self.register_buffer(f"{kind}_input_mean", torch.zeros(d, dtype=torch.float64))
            self.register_buffer(f"{kind}_input_std", torch.ones(d, dtype=torch.float64))
            self.register_buffer(f"{kind}_output_norms",
                                 torch.ones(c[f"{kind}_output_size"], dtype=torch.float64))
        self.metadata = {}

    @property
    def is_multilevel(self):
        return level_option(self.config, "max_num_levels") > 0

    def hierarchy(self, num_nodes, senders, receivers):
        """The GraphHierarchy of this structure for this network's coarsening options, rebuilt only
        when the structure changes (as gnn::GraphHierarchyCache)."""
        senders, receivers = _index_array(senders), _index_array(receivers)
        key = (int(num_nodes), senders.tobytes(), receivers.tobytes())
        if self._hierarchy_cache is None or self._hierarchy_cache[0] != key:
            hierarchy = GraphHierarchy(num_nodes, senders, receivers,
                                       level_option(self.config, "max_num_levels"),
                                       level_option(self.config, "min_coarse_nodes"))
            self._hierarchy_cache = (key, hierarchy)
        return self._hierarchy_cache[1]

    def _run_block(self, block, V, E, senders, receivers, inverse_degree):
        """One GN block; returns the new (E, V)."""
        updated_edges = block.edge_mlp(torch.cat([E, V[senders], V[receivers]], dim=1))
        aggregated = torch.zeros_like(V).index_add_(0, receivers, updated_edges)
        if self.config["aggregation"] == "mean":
            aggregated = aggregated * inverse_degree[:, None]
        updated_nodes = block.node_mlp(torch.cat([V, aggregated], dim=1))
        if self.config["residual"]:
            return E + updated_edges, V + updated_nodes
        return updated_edges, updated_nodes

    def _run_hierarchy(self, hierarchy, V, E, senders, receivers, inverse_degree):
        """Down the levels (restriction, coarse blocks) and back up (prolongation, up blocks), as
        GraphNetwork::RunHierarchy; returns the graph's (E, V)."""
        mean = self.config["aggregation"] == "mean"
        finer = []
        for level in hierarchy.levels:
            finer.append((V, E, senders, receivers, inverse_degree))
            num_coarse = level["num_nodes"]
            V = (V.new_zeros((num_coarse, V.shape[1])).index_add_(0, level["parent"], V)
                 * (1.0 / level["num_children"].to(V.dtype))[:, None])
            pairs = (E.new_zeros((level["pair_size"].shape[0], E.shape[1]))
                     .index_add_(0, level["merged_pairs"], E[level["merged_edges"]])
                     * (1.0 / level["pair_size"].to(E.dtype))[:, None])
            E = pairs.repeat_interleave(2, dim=0)  # both edges of a pair start alike
            senders, receivers = level["senders"], level["receivers"]
            inverse_degree = _inverse_in_degree(receivers, num_coarse, V.dtype) if mean else None
            for block in self.coarse_blocks:
                E, V = self._run_block(block, V, E, senders, receivers, inverse_degree)
        for level in reversed(hierarchy.levels):
            coarse_V = V
            V, E, senders, receivers, inverse_degree = finer.pop()
            V = V + self.prolongation(torch.cat([V, coarse_V[level["parent"]]], dim=1))
            for block in self.up_blocks:
                E, V = self._run_block(block, V, E, senders, receivers, inverse_degree)
        return E, V

    def _standardise(self, x, kind):
        log10 = getattr(self, f"{kind}_input_log10")
        if bool(log10.any()):
            x = torch.where(log10, torch.log10(torch.where(log10, x, torch.ones_like(x))), x)
        # As Normalizer::StandardiseInputs: float(mean), float(1 / std) with 1 / std in double.
        mean = getattr(self, f"{kind}_input_mean").to(x.dtype)
        inverse_std = (1.0 / getattr(self, f"{kind}_input_std")).to(x.dtype)
        return (x - mean) * inverse_std

    def forward(self, node_features, edge_features, senders, receivers, hierarchy=None):
        """node_features (n, d_v), edge_features (m, d_e), senders and receivers (m,) int64.
        Returns (node_outputs (n, d_v_out), edge_outputs (m, d_e_out)) in physical units.
        hierarchy: a multilevel network's GraphHierarchy of this structure (default: built by
        self.hierarchy, cached for the last structure)."""
        c = self.config
        dtype = self.node_encoder.layers[0].weight.dtype
        x_v = self._standardise(node_features.to(dtype), "node")
        x_e = self._standardise(edge_features.to(dtype), "edge")
        senders = torch.as_tensor(senders, dtype=torch.long)
        receivers = torch.as_tensor(receivers, dtype=torch.long)
        n = x_v.shape[0]
        V = self.node_encoder(x_v)
        E = self.edge_encoder(x_e)
        inverse_degree = None
        if c["aggregation"] == "mean" and (self.blocks or self.is_multilevel):
            inverse_degree = _inverse_in_degree(receivers, n, V.dtype)
        for block in self.blocks:
            E, V = self._run_block(block, V, E, senders, receivers, inverse_degree)
        if self.is_multilevel:
            if hierarchy is None:
                hierarchy = self.hierarchy(n, senders, receivers)
            elif hierarchy.num_nodes != n:
                raise ValueError(f"hierarchy: built for {hierarchy.num_nodes} nodes, the graph "
                                 f"has {n}")
            E, V = self._run_hierarchy(hierarchy, V, E, senders, receivers, inverse_degree)
        node_out = (self.node_decoder(V) * self.node_output_norms.to(dtype)
                    if self.node_decoder is not None else V.new_zeros((n, 0)))
        edge_out = (self.edge_decoder(E) * self.edge_output_norms.to(dtype)
                    if self.edge_decoder is not None else E.new_zeros((E.shape[0], 0)))
        return node_out, edge_out


def _mlp_to_json(mlp):
    if mlp is None:
        return []
    return [{"weight": [[float(v) for v in row] for row in layer.weight.detach().float().tolist()],
             "bias": [float(v) for v in layer.bias.detach().float().tolist()]}
            for layer in mlp.layers]


def _check_module(net):
    """Raises UnsupportedArchitecture unless `net` is a GraphNetwork whose layers are what its
    config says (a module changed after construction cannot be exported)."""
    if not isinstance(net, GraphNetwork):
        raise UnsupportedArchitecture(
            f"only warmstart.pytorch.GraphNetwork modules can be exported, got {type(net).__name__}")
    check_config(net.config)
    reference = GraphNetwork(net.config)
    ours = {k: tuple(v.shape) for k, v in net.state_dict().items()}
    expected = {k: tuple(v.shape) for k, v in reference.state_dict().items()}
    if ours != expected:
        extra = sorted(set(ours) - set(expected))
        differing = sorted(k for k in set(ours) & set(expected) if ours[k] != expected[k])
        missing = sorted(set(expected) - set(ours))
        raise UnsupportedArchitecture(
            "the module's layers are not gnn/'s architecture for its config: "
            + "; ".join(filter(None, [
                f"extra {', '.join(extra)}" if extra else "",
                f"missing {', '.join(missing)}" if missing else "",
                ", ".join(f"{k} is {ours[k]}, expected {expected[k]}" for k in differing)])))
    for kind in ("node", "edge"):
        std = getattr(net, f"{kind}_input_std")
        norms = getattr(net, f"{kind}_output_norms")
        if not bool((std > 0).all()) or not bool((norms > 0).all()):
            raise UnsupportedArchitecture(f"normalizer: {kind} std and output norms must be > 0")
    for name, value in net.state_dict().items():
        if value.is_floating_point() and not bool(torch.isfinite(value).all()):
            raise UnsupportedArchitecture(f"{name}: not finite (the model file cannot hold NaN/inf)")
        if value.is_floating_point() and bool(
                (value.abs() > torch.finfo(torch.float32).max).any()):
            raise UnsupportedArchitecture(f"{name}: beyond float32 (gnn/ stores float32 weights)")


def _blocks_to_json(blocks):
    return [{"edge_mlp": _mlp_to_json(b.edge_mlp), "node_mlp": _mlp_to_json(b.node_mlp)}
            for b in blocks]


def to_json(net, metadata=None):
    """The model file of `net` as a dict, as gnn::ModelToJson writes it: format version 1 for a
    single-level network (no multilevel keys), 2 for a multilevel one. The weights are rounded to
    float32, as gnn/ stores them; UnsupportedArchitecture if gnn/ cannot run it."""
    _check_module(net)
    architecture = {key: net.config[key] for key in CONFIG_KEYS}
    if net.is_multilevel:
        architecture.update({key: level_option(net.config, key) for key in MULTILEVEL_DEFAULTS})
    transforms = lambda kind: [
        {"log10": bool(a), "mean": float(b), "std": float(s)}
        for a, b, s in zip(getattr(net, f"{kind}_input_log10").tolist(),
                           getattr(net, f"{kind}_input_mean").double().tolist(),
                           getattr(net, f"{kind}_input_std").double().tolist())]
    model = {
        "format": FORMAT,
        "format_version": MULTILEVEL_FORMAT_VERSION if net.is_multilevel else FORMAT_VERSION,
        "architecture": architecture,
        "normalizer": {
            "node_inputs": transforms("node"),
            "edge_inputs": transforms("edge"),
            "node_output_norms": net.node_output_norms.double().tolist(),
            "edge_output_norms": net.edge_output_norms.double().tolist(),
        },
        "weights": {
            "node_encoder": _mlp_to_json(net.node_encoder),
            "edge_encoder": _mlp_to_json(net.edge_encoder),
            "blocks": _blocks_to_json(net.blocks),
            "node_decoder": _mlp_to_json(net.node_decoder),
            "edge_decoder": _mlp_to_json(net.edge_decoder),
        },
        "metadata": dict(net.metadata if metadata is None else metadata),
    }
    if net.is_multilevel:
        model["weights"]["coarse_blocks"] = _blocks_to_json(net.coarse_blocks)
        model["weights"]["prolongation"] = _mlp_to_json(net.prolongation)
        model["weights"]["up_blocks"] = _blocks_to_json(net.up_blocks)
    return model


def save(net, path, metadata=None):
    """Writes `net` as a model file that rodsim --model, warmstart.GraphNetwork.load and the C++
    warm starts read. The file is written next to `path` first and read back by the C++ loader:
    a document gnn/ would refuse (metadata it cannot hold, say) raises UnsupportedArchitecture with
    the loader's message, and nothing is left at `path`."""
    from . import _core
    model = to_json(net, metadata)
    path = str(path)
    temporary = path + ".tmp"
    try:
        with open(temporary, "w") as out:
            json.dump(model, out, allow_nan=False)
        try:
            _core.GraphNetwork.load(temporary)
        except ValueError as error:
            raise UnsupportedArchitecture(
                f"gnn/ cannot read the export: {str(error).replace(temporary, path)}") from None
        os.replace(temporary, path)
    finally:
        if os.path.exists(temporary):
            os.remove(temporary)


def _load_mlp(mlp, layers, key):
    if mlp is None:
        if layers:
            raise ValueError(f"{key}: expected no layers (output size 0)")
        return
    if len(layers) != len(mlp.layers):
        raise ValueError(f"{key}: expected {len(mlp.layers)} layers, found {len(layers)}")
    with torch.no_grad():
        for i, (layer, values) in enumerate(zip(mlp.layers, layers)):
            weight = torch.tensor(values["weight"], dtype=torch.float64)
            bias = torch.tensor(values["bias"], dtype=torch.float64)
            if (tuple(weight.shape) != tuple(layer.weight.shape)
                    or tuple(bias.shape) != tuple(layer.bias.shape)):
                raise ValueError(f"{key}[{i}]: expected weight {tuple(layer.weight.shape)} and bias "
                                 f"{tuple(layer.bias.shape)}, found {tuple(weight.shape)} and "
                                 f"{tuple(bias.shape)}")
            layer.weight.copy_(weight)
            layer.bias.copy_(bias)


def _load_blocks(blocks, values, key):
    if len(values) != len(blocks):
        raise ValueError(f"{key}: expected {len(blocks)}, found {len(values)}")
    for k, (block, value) in enumerate(zip(blocks, values)):
        _load_mlp(block.edge_mlp, value["edge_mlp"], f"{key}[{k}].edge_mlp")
        _load_mlp(block.node_mlp, value["node_mlp"], f"{key}[{k}].node_mlp")


def from_json(model, source="<dict>"):
    """The GraphNetwork of a model file's dict, assumed valid (load() checks a file with the C++
    loader first)."""
    version = model.get("format_version")
    if model.get("format") != FORMAT or version not in (FORMAT_VERSION, MULTILEVEL_FORMAT_VERSION):
        raise ValueError(f"{source}: not a {FORMAT} file of version {FORMAT_VERSION} or "
                         f"{MULTILEVEL_FORMAT_VERSION}")
    # As gnn::ModelFromJson: a version-1 document is single-level whatever else it holds.
    keys = CONFIG_KEYS + (tuple(MULTILEVEL_DEFAULTS) if version >= 2 else ())
    architecture = {key: model["architecture"][key] for key in keys if key in model["architecture"]}
    try:
        net = GraphNetwork(architecture)
    except UnsupportedArchitecture as error:
        raise ValueError(f"{source}: {error}") from None
    normalizer = model["normalizer"]
    with torch.no_grad():
        for kind in ("node", "edge"):
            transforms = normalizer[f"{kind}_inputs"]
            column = lambda key, dtype: torch.tensor([t[key] for t in transforms], dtype=dtype)
            getattr(net, f"{kind}_input_log10").copy_(column("log10", torch.bool))
            getattr(net, f"{kind}_input_mean").copy_(column("mean", torch.float64))
            getattr(net, f"{kind}_input_std").copy_(column("std", torch.float64))
            getattr(net, f"{kind}_output_norms").copy_(
                torch.tensor(normalizer[f"{kind}_output_norms"], dtype=torch.float64))
    weights = model["weights"]
    _load_mlp(net.node_encoder, weights["node_encoder"], f"{source}: weights.node_encoder")
    _load_mlp(net.edge_encoder, weights["edge_encoder"], f"{source}: weights.edge_encoder")
    _load_blocks(net.blocks, weights["blocks"], f"{source}: weights.blocks")
    _load_mlp(net.node_decoder, weights["node_decoder"], f"{source}: weights.node_decoder")
    _load_mlp(net.edge_decoder, weights["edge_decoder"], f"{source}: weights.edge_decoder")
    if net.is_multilevel:
        _load_blocks(net.coarse_blocks, weights["coarse_blocks"],
                     f"{source}: weights.coarse_blocks")
        _load_mlp(net.prolongation, weights["prolongation"], f"{source}: weights.prolongation")
        _load_blocks(net.up_blocks, weights["up_blocks"], f"{source}: weights.up_blocks")
    net.metadata = dict(model.get("metadata", {}))
    return net


def load(path):
    """The GraphNetwork of a model file (C++-trained or saved by `save`), ready to fine-tune. The
    file is checked by the C++ loader first: ValueError with its message (file, key, expected,
    found) if gnn/ would refuse it."""
    from . import _core
    _core.GraphNetwork.load(str(path))
    with open(path) as source:
        return from_json(json.load(source), str(path))
