#!/usr/bin/env python3
"""Write the NIR fixtures of tests/fixtures/nir/ (issue 16; the semantics are in docs/nir.md).

Every fixture is a graph built with `nir` directly and written with `nir.write` (NAME.nir), and
NAME.json beside it with:
- `graph`: the graph as `nir.read` gives it back (node types, dtypes, shapes, values, edges);
- `input`: seeded random inputs, `[step][sample][feature]`;
- `snntorch`: what `snntorch.import_nir.import_from_nir` computes on them from the file: the
  spikes of every spiking node (`[step][sample][neuron]`, keyed by node path, `/` for nesting),
  the Output node's values per step, and the parameters the importer derived (beta, threshold);
- `norse` (CubaLIF only): the same from `norse.torch.from_nir(graph, dt=1e-4)`;
- `agreement`: docs/nir.md's equations in numpy float32 against snnTorch (and Norse against
  snnTorch): spike mismatches and the largest output difference; `margin`: the smallest
  |v - threshold| the equations met per spiking node, i.e. how close the run came to a tie.
`zoo` has no run: it is every supported node type (and metadata) for the reader.

    python3 -m venv .venv-nir
    .venv-nir/bin/pip install -r scripts/requirements-nir.txt
    .venv-nir/bin/python scripts/make_nir_fixtures.py
"""

import argparse
import json
import pathlib
from importlib.metadata import version

import nir
import numpy as np
import snntorch as snn
import torch
from snntorch.import_nir import import_from_nir

DT = 1e-4  # snnTorch's fixed dt in export_nir.py and import_nir.py
SEED = 16
F32 = np.float32
ROOT = pathlib.Path(__file__).resolve().parent.parent


def leaky(n, beta, threshold):
    """nir.LIF as snnTorch's exporter writes Leaky(beta, threshold): tau = dt/(1-beta), r = tau/dt."""
    beta = np.full(n, beta, F32)
    tau = DT / (1 - beta)
    return nir.LIF(
        tau=tau,
        r=tau / DT,
        v_leak=np.zeros_like(beta),
        v_threshold=np.full(n, threshold, F32),
        v_reset=np.zeros(n, F32),
    )


def synaptic(n, alpha, beta, threshold):
    """nir.CubaLIF as snnTorch's exporter writes Synaptic(alpha, beta, threshold)."""
    alpha = np.full(n, alpha, F32)
    beta = np.full(n, beta, F32)
    tau_syn = DT / (1 - alpha)
    tau_mem = DT / (1 - beta)
    return nir.CubaLIF(
        tau_syn=tau_syn,
        tau_mem=tau_mem,
        r=tau_mem / DT,
        v_leak=np.zeros_like(beta),
        v_threshold=np.full(n, threshold, F32),
        v_reset=np.zeros(n, F32),
        w_in=tau_syn / DT,
    )


def affine(rng, n_out, n_in, scale, bias_mean=0.0, bias_scale=0.1):
    weight = rng.normal(0.0, scale / np.sqrt(n_in), (n_out, n_in)).astype(F32)
    bias = rng.normal(bias_mean, bias_scale, n_out).astype(F32)
    return nir.Affine(weight=weight, bias=bias)


def chain(nodes):
    """A graph whose nodes (name, node) are connected in the order given."""
    names = [name for name, _ in nodes]
    return nir.NIRGraph(nodes=dict(nodes), edges=list(zip(names, names[1:])))


def paper(rng):
    return chain(
        [
            ("input", nir.Input(input_type=np.array([5]))),
            ("fc1", affine(rng, 24, 5, 2.0, bias_mean=0.2)),
            ("lif1", leaky(24, 0.9, 1.0)),
            ("fc2", affine(rng, 3, 24, 1.5)),
            ("output", nir.Output(output_type=np.array([3]))),
        ]
    )


def two_hidden(rng):
    return chain(
        [
            ("input", nir.Input(input_type=np.array([5]))),
            ("fc1", affine(rng, 32, 5, 2.0, bias_mean=0.2)),
            ("lif1", leaky(32, 0.85, 1.0)),
            ("fc2", affine(rng, 16, 32, 2.5, bias_mean=0.1)),
            ("lif2", leaky(16, 0.95, 0.5)),
            ("fc3", affine(rng, 3, 16, 1.5)),
            ("output", nir.Output(output_type=np.array([3]))),
        ]
    )


def recurrent(rng):
    """A LIF population with a recurrent Affine, nested the way snnTorch exports RLeaky."""
    n = 16
    rlif = nir.NIRGraph(
        nodes={
            "input": nir.Input(input_type=np.array([n])),
            "lif": leaky(n, 0.9, 1.0),
            "w_rec": affine(rng, n, n, 1.0, bias_scale=0.05),
            "output": nir.Output(output_type=np.array([n])),
        },
        edges=[("input", "lif"), ("lif", "w_rec"), ("w_rec", "lif"), ("lif", "output")],
    )
    return chain(
        [
            ("input", nir.Input(input_type=np.array([5]))),
            ("fc1", affine(rng, n, 5, 1.5, bias_mean=0.1)),
            ("rlif", rlif),
            ("fc2", affine(rng, 3, n, 1.5)),
            ("output", nir.Output(output_type=np.array([3]))),
        ]
    )


def cubalif(rng):
    return chain(
        [
            ("input", nir.Input(input_type=np.array([5]))),
            ("fc1", affine(rng, 16, 5, 1.0, bias_mean=0.05, bias_scale=0.05)),
            ("lif1", synaptic(16, 0.8, 0.9, 1.0)),
            ("fc2", affine(rng, 3, 16, 1.5)),
            ("output", nir.Output(output_type=np.array([3]))),
        ]
    )


def zoo(rng):
    """Every node type the reader supports, float64 and float32, with metadata; no run."""
    n = 4
    f64 = lambda *shape: rng.normal(0.0, 1.0, shape)  # noqa: E731
    pos = lambda: rng.uniform(1e-3, 1e-2, n)  # noqa: E731
    ones = np.ones(n)
    graph = chain(
        [
            ("input", nir.Input(input_type=np.array([2, 3]))),
            ("flatten", nir.Flatten(input_type={"input": np.array([2, 3])}, start_dim=0, end_dim=-1)),
            (
                "affine",
                nir.Affine(
                    weight=f64(n, 6),
                    bias=f64(n),
                    metadata={"note": "float64 affine", "dt": DT, "gain": np.array([1.5, 2.5])},
                ),
            ),
            ("delay", nir.Delay(delay=np.array([1.0, 2.0, 3.0, 4.0]))),
            ("scale", nir.Scale(scale=f64(n).astype(F32))),
            ("threshold", nir.Threshold(threshold=np.full(n, 0.25))),
            ("if", nir.IF(r=ones, v_threshold=np.full(n, 0.5), v_reset=np.full(n, -0.1))),
            ("linear", nir.Linear(weight=f64(n, n).astype(F32))),
            ("li", nir.LI(tau=pos(), r=ones * 2.0, v_leak=np.full(n, 0.01))),
            ("i", nir.I(r=ones * 0.5)),
            ("cubali", nir.CubaLI(tau_syn=pos(), tau_mem=pos(), r=ones, v_leak=np.zeros(n), w_in=ones * 3.0)),
            (
                "lif",
                nir.LIF(tau=pos(), r=ones, v_leak=np.zeros(n), v_threshold=ones, v_reset=np.zeros(n)),
            ),
            ("cubalif", nir.CubaLIF(tau_syn=pos(), tau_mem=pos(), r=ones, v_leak=np.zeros(n), v_threshold=ones)),
            ("output", nir.Output(output_type=np.array([n]))),
        ]
    )
    graph.metadata = {"source": "scripts/make_nir_fixtures.py", "steps": 12}
    return graph


FIXTURES = {
    "paper": (paper, 12, "the paper's network: Input(5) -> Affine(5->24) -> LIF(24) -> Affine(24->3) -> Output"),
    "two_hidden": (two_hidden, 16, "Input(5) -> Affine -> LIF(32) -> Affine -> LIF(16) -> Affine(16->3) -> Output"),
    "recurrent": (
        recurrent,
        16,
        "Input(5) -> Affine -> NIRGraph{LIF(16) <-> recurrent Affine(16x16)} (snnTorch's RLeaky export) -> Affine -> Output",
    ),
    "cubalif": (cubalif, 16, "Input(5) -> Affine -> CubaLIF(16) -> Affine(16->3) -> Output; snnTorch and Norse"),
    "zoo": (zoo, 0, "every supported node type, float32 and float64, metadata; read-only (no run)"),
}


def value(v):
    """An array or scalar as {dtype, shape, data}, a string as {string}."""
    if isinstance(v, (str, bytes)):
        return {"string": v.decode() if isinstance(v, bytes) else v}
    a = np.asarray(v)
    return {"dtype": str(a.dtype), "shape": list(a.shape), "data": a.ravel().tolist()}


def describe(node):
    """The node as nir.read gave it: type, parameters (what nir.write stores), metadata, subgraph."""
    out = {"type": type(node).__name__}
    if isinstance(node, nir.NIRGraph):
        out["nodes"] = {k: describe(v) for k, v in node.nodes.items()}
        out["edges"] = [list(e) for e in node.edges]
    else:
        params = node.to_dict()
        for key in ("type", "metadata"):
            params.pop(key, None)
        out["params"] = {k: value(v) for k, v in params.items()}
    out["metadata"] = {k: value(v) for k, v in (node.metadata or {}).items()}
    return out


def inputs(rng, steps, batch, width):
    """Smooth windows: a per-sample level plus small per-step noise, like feature windows."""
    base = rng.normal(0.0, 1.0, (1, batch, width))
    return (base + 0.2 * rng.normal(0.0, 1.0, (steps, batch, width))).astype(F32)


def input_first(graph):
    """List the nodes from the Input along the edges, in every (sub)graph.

    nirtorch 2.6 wires nodes in dict order and, when it reaches a nested NIRGraph before the node
    feeding it, rebuilds the nested graph and fails ('GraphModule' object has no attribute 'items').
    """
    order = [k for k, v in graph.nodes.items() if isinstance(v, nir.Input)]
    for name in order:
        order += [d for s, d in graph.edges if s == name and d not in order]
    order += [k for k in graph.nodes if k not in order]
    graph.nodes = {k: graph.nodes[k] for k in order}
    for node in graph.nodes.values():
        if isinstance(node, nir.NIRGraph):
            input_first(node)
    return graph


def spiking_modules(net, kinds):
    return [(name.replace(".", "/"), m) for name, m in net.named_modules() if isinstance(m, kinds)]


def simulate(net, x, kinds, first):
    """Steps `net` (called as net(x_t, state) -> (output, state)) and records spikes by hooks."""
    spikes = {}
    for name, module in spiking_modules(net, kinds):
        module.register_forward_hook(
            lambda m, i, o, name=name: spikes.setdefault(name, []).append(first(o).detach().numpy().copy())
        )
    outputs, state = [], None
    with torch.no_grad():
        for t in range(x.shape[0]):
            out, state = net(torch.from_numpy(x[t]), state)
            outputs.append(out.detach().numpy().copy())
    return {k: np.stack(v) for k, v in spikes.items()}, np.stack(outputs)


def run_snntorch(path, x):
    net = import_from_nir(input_first(nir.read(path)))
    spikes, output = simulate(net, x, (snn.Leaky, snn.Synaptic), lambda o: o)
    imported = {}
    for name, m in spiking_modules(net, (snn.Leaky, snn.Synaptic)):
        entry = {
            "module": type(m).__name__,
            "beta": value(m.beta.detach().numpy()),
            "threshold": value(m.threshold.detach().numpy()),
            "reset_mechanism": m.reset_mechanism,
            "reset_delay": m.reset_delay,
        }
        if isinstance(m, snn.Synaptic):
            entry["alpha"] = value(m.alpha.detach().numpy())
        imported[name] = entry
    return spikes, output, imported


def run_norse(path, x):
    import norse.torch as norse
    from norse.torch.module.lif_box import LIFBoxCell

    net = norse.from_nir(input_first(nir.read(path)), dt=DT)
    return simulate(net, x, (LIFBoxCell,), lambda o: o[0])


class Equations:
    """docs/nir.md's discrete-time equations (snnTorch's import) in numpy, in the files' dtype.

    Nodes run in the order reached from the Input along the edges; an edge back to an earlier node
    carries that node's output of the previous step (zero in step 0), as nirtorch does.
    """

    def __init__(self, graph):
        self.graph = input_first(graph)
        self.order = list(self.graph.nodes)
        self.state, self.prev, self.margin, self.spikes = {}, {}, {}, {}
        self.sub = {k: Equations(v) for k, v in self.graph.nodes.items() if isinstance(v, nir.NIRGraph)}

    def step(self, x):
        out = {}
        for name in self.order:
            node = self.graph.nodes[name]
            srcs = [s for s, d in self.graph.edges if d == name]
            parts = [out[s] if s in out else self.prev.get(s, 0.0) for s in srcs]
            i = x if isinstance(node, nir.Input) else sum(parts[1:], parts[0])
            out[name] = self.node(name, node, i)
        self.prev = out
        return next(out[k] for k, v in self.graph.nodes.items() if isinstance(v, nir.Output))

    def node(self, name, node, i):
        if isinstance(node, (nir.Input, nir.Output)):
            return i
        if isinstance(node, nir.Affine):
            return i @ node.weight.T + node.bias
        if isinstance(node, nir.Linear):
            return i @ node.weight.T
        if isinstance(node, nir.NIRGraph):
            return self.sub[name].step(i)
        if isinstance(node, nir.LIF):
            beta = 1 - DT / node.tau
            w_scale = node.r * DT / node.tau
            theta = np.unique(node.v_threshold / (1 if np.allclose(w_scale, 1) else w_scale))[0]
            u = self.state.get(name, np.zeros_like(i))
            v = beta * u + i
        elif isinstance(node, nir.CubaLIF):
            alpha, beta = 1 - DT / node.tau_syn, 1 - DT / node.tau_mem
            w_scale = node.w_in * DT / node.tau_syn
            theta = np.unique(node.v_threshold / (1 if np.allclose(w_scale, 1) else w_scale))[0]
            syn, u = self.state.get(name, (np.zeros_like(i), np.zeros_like(i)))
            syn = alpha * syn + i
            v = beta * u + syn
        else:
            raise ValueError(f"no equations for {type(node).__name__}")
        s = (v > theta).astype(v.dtype)
        u = v - s * v
        self.state[name] = (syn, u) if isinstance(node, nir.CubaLIF) else u
        self.margin[name] = min(self.margin.get(name, np.inf), float(np.min(np.abs(v - theta))))
        self.spikes.setdefault(name, []).append(s)
        return s

    def all_spikes(self, prefix=""):
        out = {prefix + k: np.stack(v) for k, v in self.spikes.items()}
        for k, sub in self.sub.items():
            out.update(sub.all_spikes(prefix + k + "/"))
        return out

    def all_margins(self, prefix=""):
        out = {prefix + k: v for k, v in self.margin.items()}
        for k, sub in self.sub.items():
            out.update(sub.all_margins(prefix + k + "/"))
        return out


def compare(spikes_a, out_a, spikes_b, out_b):
    return {
        "spike_mismatches": int(sum((spikes_a[k] != spikes_b[k]).sum() for k in spikes_b)),
        "spikes_compared": int(sum(v.size for v in spikes_b.values())),
        "output_max_abs_diff": float(np.max(np.abs(out_a - out_b))),
    }


def run_record(spikes, output):
    return {
        "spikes": {k: v.astype(np.int8).tolist() for k, v in sorted(spikes.items())},
        "output": output.tolist(),
    }


def make(name, build, steps, description, out_dir, index):
    rng = np.random.default_rng(SEED + index)
    path = out_dir / f"{name}.nir"
    nir.write(path, build(rng))
    graph = nir.read(path)
    record = {
        "fixture": name,
        "description": description,
        "generated_by": "scripts/make_nir_fixtures.py",
        "versions": {p: version(p) for p in ("nir", "nirtorch", "h5py", "numpy", "torch", "snntorch", "norse")},
        "nir_file_version": nir.serialization.read_version(path),
        "dt": DT,
        "seed": SEED + index,
        "graph": describe(graph),
    }
    print(f"{name}: {description}")
    if steps:
        x = inputs(rng, steps, 8, 5)
        record.update(steps=steps, batch=x.shape[1], input=x.tolist())
        spikes, output, imported = run_snntorch(path, x)
        record["snntorch"] = run_record(spikes, output) | {"imported": imported}
        eq = Equations(nir.read(path))
        eq_out = np.stack([eq.step(x[t]) for t in range(steps)])
        record["agreement"] = {"equations_vs_snntorch": compare(eq.all_spikes(), eq_out, spikes, output)}
        record["margin"] = eq.all_margins()
        if name == "cubalif":
            n_spikes, n_output = run_norse(path, x)
            n_spikes = {"lif1": n_spikes.pop("lif1/lif")} | n_spikes
            record["norse"] = run_record(n_spikes, n_output)
            record["agreement"]["norse_vs_snntorch"] = compare(n_spikes, n_output, spikes, output)
        for k, v in sorted(spikes.items()):
            print(f"  {k}: {int(v.sum())} spikes of {v.size}, rate {v.mean():.3f}, margin {record['margin'][k]:.2e}")
        print(f"  output[0][0] = {output[0][0].tolist()}, mean over steps[0] = {output[:, 0].mean(0).tolist()}")
        for k, v in record["agreement"].items():
            print(f"  {k}: {v}")
    for node_name, node in record["graph"]["nodes"].items():
        shapes = {k: v.get("shape") for k, v in node.get("params", {}).items()}
        print(f"  {node_name}: {node['type']} {shapes}")
    (out_dir / f"{name}.json").write_text(json.dumps(record, indent=1) + "\n")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, default=ROOT / "tests" / "fixtures" / "nir")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)
    for index, (name, (build, steps, description)) in enumerate(FIXTURES.items()):
        make(name, build, steps, description, args.out, index)


if __name__ == "__main__":
    main()
