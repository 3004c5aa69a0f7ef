#!/usr/bin/env python3
"""Check that a NIR graph spikelane exports gives spikelane's predictions in Python.

For a trained SNN model file (reset to zero: `spikelane train --model snn --reset zero`) and a
windows CSV, this
- runs `spikelane export --model M --out snn.nir` and `spikelane eval --predictions` on the model
  (spikelane's own predictions, its trainer's forward pass on normalised windows) and on the
  exported `snn.nir` (spikelane's NIR reader and engine, raw windows);
- reads `snn.nir` with `nir.read` and checks the graph (Input(5) -> Affine -> LIF -> Affine ->
  Output, snnTorch's LIF parameters, metadata);
- runs it with snnTorch's `import_from_nir` on the raw features of every window of the split
  (one batch, 12 steps), takes the mean over the steps of the Output, its softmax and argmax,
  and compares with spikelane's predictions and probabilities.
The normalisation is folded into fc1 and torch sums in its own order, so a window may only
differ where two class scores (or a membrane and the threshold) are within float32 rounding;
the report gives the number of differing windows and the largest probability difference.
CI does not run this (it needs scripts/requirements-nir.txt):

    .venv-nir/bin/python scripts/check_nir_export.py --model zero.ron --windows w.csv

(`--allow-reset-change` for a model trained with another reset.)
"""

import argparse
import csv
import pathlib
import subprocess
import sys
import tempfile

import nir
import numpy as np
import torch

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from make_nir_fixtures import ROOT, input_first  # noqa: E402

FEATURES = ["dy", "vx", "ax", "vy", "ay"]
STEPS = 12


def spikelane(args, *command):
    cmd = args.spikelane.split() + list(command)
    subprocess.run(cmd, cwd=ROOT, check=True, stdout=subprocess.DEVNULL)


def windows(path, split):
    """Raw features [step][window][feature] and labels of the split's windows, in file order."""
    rows = [r for r in csv.DictReader(open(path)) if split == "all" or r["split"] == split]
    x = np.array([[[float(r[f"{f}_{t}"]) for f in FEATURES] for r in rows] for t in range(STEPS)], np.float32)
    return x, np.array([int(r["label"]) for r in rows])


def predictions(path):
    """Class probabilities per window from `spikelane eval --predictions`."""
    rows = list(csv.DictReader(open(path)))
    return np.array([[float(r[k]) for k in ("p_keep", "p_left", "p_right")] for r in rows])


def check_graph(graph):
    problems = []
    types = {k: type(v).__name__ for k, v in graph.nodes.items()}
    if sorted(types.values()) != ["Affine", "Affine", "Input", "LIF", "Output"]:
        problems.append(f"nodes: {types}")
    lif = next(v for v in graph.nodes.values() if isinstance(v, nir.LIF))
    if not np.allclose(lif.r * 1e-4 / lif.tau, 1.0) or np.any(lif.v_leak != 0) or np.any(lif.v_reset != 0):
        problems.append("LIF is not written the way snnTorch exports Leaky (r = tau/dt, v_leak = v_reset = 0)")
    for key in ("input", "class_scores", "labels"):
        if key not in graph.metadata:
            problems.append(f"metadata lacks `{key}`")
    return problems


def run_snntorch(graph, x):
    from snntorch.import_nir import import_from_nir

    net = import_from_nir(input_first(graph))
    outputs, state = [], None
    with torch.no_grad():
        for t in range(x.shape[0]):
            out, state = net(torch.from_numpy(x[t]), state)
            outputs.append(out.numpy().copy())
    scores = np.stack(outputs).astype(np.float64).mean(axis=0)
    e = np.exp(scores - scores.max(axis=1, keepdims=True))
    return e / e.sum(axis=1, keepdims=True)


def compare(name, probs, want):
    differ = np.flatnonzero(probs.argmax(1) != want.argmax(1))
    gap = np.abs(probs - want).max()
    print(f"  {name}: {len(want) - len(differ)} of {len(want)} predictions equal, largest |Δp| = {gap:.2e}")
    for i in differ[:10]:
        print(f"    window {i}: spikelane p = {want[i].round(6).tolist()}, {name} p = {probs[i].round(6).tolist()}")
    return len(differ)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=pathlib.Path, required=True, help="SNN model file (reset to zero)")
    parser.add_argument("--windows", type=pathlib.Path, required=True)
    parser.add_argument("--split", default="test")
    parser.add_argument("--spikelane", default="cargo run --release -q --", help="how to run spikelane")
    parser.add_argument(
        "--allow-reset-change",
        action="store_true",
        help="export a model with another reset as reset to zero; snnTorch is then compared with "
        "spikelane's run of the written graph (the model's own predictions differ by design)",
    )
    args = parser.parse_args()
    args.model, args.windows = args.model.resolve(), args.windows.resolve()
    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        exported = tmp / "snn.nir"
        common = ["--windows", str(args.windows), "--split", args.split]
        change = ["--allow-reset-change", *common] if args.allow_reset_change else []
        spikelane(args, "export", "--model", str(args.model), "--out", str(exported), *change)
        spikelane(args, "eval", "--model", str(args.model), *common, "--predictions", str(tmp / "own.csv"))
        spikelane(args, "eval", "--model", str(exported), *common, "--predictions", str(tmp / "nir.csv"))
        own, rust = predictions(tmp / "own.csv"), predictions(tmp / "nir.csv")
        graph = nir.read(exported)
        problems = check_graph(graph)
        x, _ = windows(args.windows, args.split)
        print(f"{args.model.name} -> snn.nir: {len(graph.nodes)} nodes, {len(own)} {args.split} windows")
        for p in problems:
            print(f"  graph: {p}")
        if args.allow_reset_change:
            print("  (reset changed to zero: the written graph is compared with spikelane's run of it)")
            compare("spikelane reading snn.nir vs the model", rust, own)
            differ = compare("snnTorch import_from_nir(snn.nir)", run_snntorch(graph, x), rust)
        else:
            differ = compare("spikelane reading snn.nir", rust, own)
            differ += compare("snnTorch import_from_nir(snn.nir)", run_snntorch(graph, x), own)
    print("ok" if not problems else "FAILED", f"({differ} differing predictions)")
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
