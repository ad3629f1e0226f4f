#!/usr/bin/env python3
"""Outer-loop effort p-values of `dq-lab experiment` over many seeds (docs/control-law.md,
"Outer-loop effort: what the paper's p-values mean here").

For each spread (both readings of the paper's N(q0, 0.5), and smaller standard deviations) it
runs the experiment once per seed and prints, for the outer-effort integral, max and mean: the
median and largest rank-sum p-value, the share of seeds with p >= 0.05, the share with an
equivalence p < 0.05, and whether ACLog's effort was above ACIm's on every pose.

Standard library only. Build first: cargo build --release -p dq-lab
Run: python3 tools/experiment/outer_effort_scan.py [--bin target/release/dq-lab] [--seeds 50]
"""
import argparse
import json
import statistics
import subprocess
import tempfile
from pathlib import Path

KEYS = ["outer_effort_integral", "outer_effort_max", "outer_effort_mean"]


def run(binary, seed, extra, path):
    subprocess.run([binary, "experiment", "--seed", str(seed), *extra, "--json", str(path)],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return json.loads(path.read_text())["statistical"]["metrics"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bin", default="target/release/dq-lab")
    parser.add_argument("--seeds", type=int, default=50, help="seeds for the two readings")
    parser.add_argument("--sigma-seeds", type=int, default=20, help="seeds for each smaller sigma")
    args = parser.parse_args()
    spreads = [("sigma 0.5, std reading", ["--sampling-spread", "std"], args.seeds),
               ("sigma 0.5, variance reading", ["--sampling-spread", "variance"], args.seeds)]
    spreads += [(f"sd {s}", ["--sigma", s], args.sigma_seeds) for s in ["0.4", "0.3", "0.2"]]
    fmt = lambda values: ", ".join(f"{v:.2g}" for v in values)
    share = lambda flags: ", ".join(f"{100 * sum(f) / len(f):.0f} %" for f in flags)
    with tempfile.TemporaryDirectory() as tmp:
        for name, extra, seeds in spreads:
            results = [run(args.bin, s, extra, Path(tmp) / "r.json") for s in range(1, seeds + 1)]
            p = [[r[k]["p_value"] for r in results] for k in KEYS]
            eq = [[r[k]["equivalence_p"] < 0.05 for r in results] for k in KEYS]
            above = all(a > b for r in results for k in KEYS
                        for a, b in zip(r[k]["aclog"], r[k]["acim"]))
            print(f"{name} ({seeds} seeds): median p {fmt(statistics.median(x) for x in p)}; "
                  f"largest p {fmt(max(x) for x in p)}; "
                  f"p >= 0.05 {share([[v >= 0.05 for v in x] for x in p])}; "
                  f"equivalent {share(eq)}; ACLog above on every pose: {above}")


if __name__ == "__main__":
    main()
