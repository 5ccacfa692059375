"""The PyTorch round trip: `rodsim generate` data into numpy (warmstart.rod.generate), a small
model of gnn/'s architecture trained in PyTorch (warmstart.pytorch), saved as a model file, and
used as the learned guess of the rod simulator from Python and by `rodsim simulate --model`.

The model is the paper's encoding (dlambda from scratch) trained for a few epochs on the MSE of
the normalised outputs, gnn's default loss: a demonstration of the interop, not a guess that pays
(docs/learned_warm_start.md has the trained ones). --levels N trains gnn/'s multilevel network
instead (graph U-Net, as `rodsim train --levels N --blocks 1`). Run from the build tree:
    PYTHONPATH=build/python /usr/bin/python3 examples/python/train_in_pytorch.py --out model.json
"""
import argparse
import pathlib
import subprocess
import time

import numpy as np
import torch

import warmstart as ws
from warmstart import pytorch

ROOT = pathlib.Path(__file__).resolve().parents[2]
LOG10_EDGE_FEATURES = (3, 4)  # Young's and torsion moduli (Pa), as rod::RodNormalizerLayout


def fit_normaliser(net, samples):
    """gnn's Normalizer::Fit: input mean and std (after log10 where flagged), max-abs output norms."""
    with torch.no_grad():
        for kind in ("node", "edge"):
            inputs = np.concatenate([s[f"{kind}_features"] for s in samples]).astype(np.float64)
            log10 = np.zeros(inputs.shape[1], dtype=bool)
            if kind == "edge":
                log10[list(LOG10_EDGE_FEATURES)] = True
                inputs[:, log10] = np.log10(inputs[:, log10])
            std = inputs.std(axis=0)
            getattr(net, f"{kind}_input_log10").copy_(torch.from_numpy(log10))
            getattr(net, f"{kind}_input_mean").copy_(torch.from_numpy(inputs.mean(axis=0)))
            getattr(net, f"{kind}_input_std").copy_(torch.from_numpy(np.where(std > 0, std, 1.0)))
            targets = np.concatenate([s[f"{kind}_targets"] for s in samples]).astype(np.float64)
            norms = np.abs(targets).max(axis=0)
            getattr(net, f"{kind}_output_norms").copy_(torch.from_numpy(np.where(norms > 0, norms, 1.0)))


def train(net, samples, epochs, seed):
    tensors = [{k: torch.as_tensor(v) for k, v in s.items()} for s in samples]
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)
    generator = np.random.default_rng(seed)
    for epoch in range(epochs):
        total = 0.0
        for index in generator.permutation(len(tensors)):
            s = tensors[index]
            optimizer.zero_grad()
            nodes, edges = net(s["node_features"], s["edge_features"], s["senders"], s["receivers"])
            # gnn's MseLoss with node weight 0.01: the MSE of the outputs divided by their norms.
            loss = (0.01 * (((nodes - s["node_targets"]) / net.node_output_norms.float()) ** 2).mean()
                    + (((edges - s["edge_targets"]) / net.edge_output_norms.float()) ** 2).mean())
            loss.backward()
            optimizer.step()
            total += float(loss)
        print(f"  epoch {epoch + 1}: mean loss {total / len(tensors):.4g}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trajectories", type=int, default=8)
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--epochs", type=int, default=3)
    parser.add_argument("--levels", type=int, default=0,
                        help="coarse levels at most (0: the paper's single-level network)")
    parser.add_argument("--out", default="torch_model.json")
    parser.add_argument("--rodsim", default=str(ROOT / "build" / "bin" / "rodsim"))
    args = parser.parse_args()
    torch.manual_seed(1)

    start = time.perf_counter()
    data = ws.rod.generate("bending_rod", num_trajectories=args.trajectories, num_steps=args.steps,
                           seed=1)
    samples = data["samples"]
    print(f"{len(samples)} samples from {args.trajectories} bending-rod trajectories in "
          f"{time.perf_counter() - start:.1f} s")
    first = samples[0]
    config = pytorch.paper_config(
        first["node_features"].shape[1], first["edge_features"].shape[1],
        first["node_targets"].shape[1], first["edge_targets"].shape[1])
    if args.levels > 0:
        config = dict(pytorch.multilevel_config(config, max_num_levels=args.levels), num_blocks=1)
    net = pytorch.GraphNetwork(config, seed=1)
    fit_normaliser(net, samples)
    start = time.perf_counter()
    train(net, samples, args.epochs, seed=1)
    print(f"trained {args.epochs} epochs in {time.perf_counter() - start:.1f} s")
    pytorch.save(net, args.out, metadata={
        "rod_encoding": data["encoding"],
        "command": "examples/python/train_in_pytorch.py", "seed": 1,
        "data": {"scenario": "bending_rod", "trajectories": args.trajectories, "steps": args.steps}})

    scene = ROOT / "scenes" / "bending_rod.json"
    for label, model in (("zero guess", None), ("torch model", args.out)):
        sim = ws.rod.Simulator(scene, model=model)
        summaries = sim.run()
        print(f"{label:12s} ({sim.warm_start_name}): "
              f"{sum(s.num_inner_iterations for s in summaries)} inner iterations over "
              f"{len(summaries)} steps")
    if pathlib.Path(args.rodsim).exists():
        line = subprocess.run([args.rodsim, "simulate", "--scene", str(scene), "--model", args.out,
                               "--quiet"], check=True, capture_output=True, text=True).stdout
        print("rodsim simulate --model:", line.strip())


if __name__ == "__main__":
    main()
