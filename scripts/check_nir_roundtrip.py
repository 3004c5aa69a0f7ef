#!/usr/bin/env python3
"""Check that files written by spikelane-nir's writer read in Python exactly as the originals.

Rewrites every fixture of tests/fixtures/nir with the Rust writer (`cargo run -p spikelane-nir
--example rewrite`, or takes the files from --rust DIR) and checks, for each:
- h5py: the same datasets (paths), each with the same dtype (strings: variable-length UTF-8),
  shape and values as in the file `nir.write` wrote;
- `nir.read`: the same graph (node types, parameter dtypes, shapes, values, edges, metadata) as
  recorded in NAME.json;
- snnTorch's `import_from_nir` (and Norse's `from_nir` for cubalif) on the rewritten file give
  the spikes and outputs recorded in NAME.json, bit for bit.
CI does not run this (it needs the Python packages of scripts/requirements-nir.txt):

    .venv-nir/bin/python scripts/check_nir_roundtrip.py
"""

import argparse
import json
import pathlib
import subprocess
import sys
import tempfile

import h5py
import nir
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from make_nir_fixtures import ROOT, describe, run_norse, run_snntorch  # noqa: E402


def datasets(path):
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: out.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) else None)
        kinds = {}
        f.visititems(
            lambda name, obj: kinds.__setitem__(name, (obj.dtype, h5py.check_string_dtype(obj.dtype), obj.shape))
            if isinstance(obj, h5py.Dataset)
            else None
        )
    return out, kinds


def check_file(original, rewritten, record):
    problems = []
    values_a, kinds_a = datasets(original)
    values_b, kinds_b = datasets(rewritten)
    if sorted(kinds_a) != sorted(kinds_b):
        problems.append(f"datasets differ: {sorted(set(kinds_a) ^ set(kinds_b))}")
    for name in sorted(set(kinds_a) & set(kinds_b)):
        if kinds_a[name] != kinds_b[name]:
            problems.append(f"{name}: {kinds_a[name]} vs {kinds_b[name]}")
        elif not np.array_equal(values_a[name], values_b[name]):
            problems.append(f"{name}: values differ")
    if describe(nir.read(rewritten)) != record["graph"]:
        problems.append("nir.read gives another graph than the fixture's")
    if "input" in record:
        x = np.array(record["input"], dtype=np.float32)
        runs = {"snntorch": lambda: run_snntorch(rewritten, x)[:2]}
        if "norse" in record:
            runs["norse"] = lambda: run_norse(rewritten, x)
        for lib, run in runs.items():
            spikes, output = run()
            if lib == "norse":
                spikes = {"lif1": spikes.pop("lif1/lif")} | spikes
            want = record[lib]
            if {k: v.astype(int).tolist() for k, v in spikes.items()} != want["spikes"]:
                problems.append(f"{lib}: spikes differ")
            if output.tolist() != want["output"]:
                problems.append(f"{lib}: outputs differ")
    return problems


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fixtures", type=pathlib.Path, default=ROOT / "tests" / "fixtures" / "nir")
    parser.add_argument("--rust", type=pathlib.Path, help="files already rewritten (default: run the example)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        rust = args.rust or pathlib.Path(tmp)
        if args.rust is None:
            cmd = ["cargo", "run", "-q", "-p", "spikelane-nir", "--example", "rewrite", "--", str(args.fixtures), tmp]
            subprocess.run(cmd, cwd=ROOT, check=True)
        passed = failed = 0
        for record_path in sorted(args.fixtures.glob("*.json")):
            record = json.loads(record_path.read_text())
            name = record_path.stem
            problems = check_file(args.fixtures / f"{name}.nir", rust / f"{name}.nir", record)
            print(f"{name}: {'ok' if not problems else 'FAILED'}")
            for p in problems:
                print(f"  {p}")
            passed, failed = passed + (not problems), failed + bool(problems)
    print(f"{passed} passed, {failed} failed")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
