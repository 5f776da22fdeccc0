#!/usr/bin/env python3
"""Builds markdown tables of criterion's estimates (medians), for BENCHMARKS.md.

Usage: python3 benches/summarize.py [CRITERION_DIR]

CRITERION_DIR defaults to $CARGO_TARGET_DIR/criterion, else target/criterion. Reads
<group>/<function>/<parameter>/new/{estimates,benchmark}.json; prints Markdown to stdout.
"""

import json
import os
import sys
from pathlib import Path

NS = [1, 2, 3, 4, 6, 8, 12, 16]
QS = [0, 1, 2, 4]
VARIANTS = [
    ("generated", "generated (Controller::control)"),
    ("batch", "generated, batched (Controller::control_batch)"),
    ("kernel", "raw kernel value_gradient_n"),
    ("value_only", "generated value only (Controller::value)"),
    ("kernel_value", "raw kernel value_n"),
    ("reference_value", "reference::value (f64, no derivatives)"),
    ("num_dual", "num-dual gradient (reference::value_gradient)"),
    ("central_diff", "central differences (2(n+1) reference::value)"),
    ("sin_cos", "f64::sin_cos yardstick"),
    ("polynomial_sin_cos", "lbcs::trig::sin_cos (the kernels' polynomial)"),
]


def criterion_dir():
    if len(sys.argv) > 1:
        return Path(sys.argv[1])
    target = os.environ.get("CARGO_TARGET_DIR", "target")
    return Path(target) / "criterion"


def elements(path):
    """Elements per iteration of one benchmark (its throughput; 1 when none is set)."""
    meta = json.loads((path / "new" / "benchmark.json").read_text())
    throughput = meta.get("throughput") or {}
    return throughput.get("Elements") or throughput.get("elements") or 1


def load(path):
    """Median of one benchmark, in ns per element (per iteration when no throughput is set)."""
    estimates = path / "new" / "estimates.json"
    if not estimates.exists():
        return None
    median = json.loads(estimates.read_text())["median"]["point_estimate"]
    return median / elements(path)


def load_best(path):
    """The fastest sample, in ns per element: a noise-robust companion of the median on a busy
    machine (contention only ever adds time)."""
    sample = path / "new" / "sample.json"
    if not sample.exists():
        return None
    data = json.loads(sample.read_text())
    return min(t / i for t, i in zip(data["times"], data["iters"])) / elements(path)


def load_grid(root, loader):
    """`loader` applied to every (variant, n, q) of the gradient grid."""
    return {
        (variant, n, q): loader(root / "gradient" / variant / f"n{n:02}_q{q}")
        for variant, _ in VARIANTS
        for n in NS
        for q in QS
    }


def print_grid(grid, heading):
    """One n × q table per variant; `heading(variant, title)` gives each table's heading."""
    for variant, title in VARIANTS:
        print(f"{heading(variant, title)}\n")
        print("| n \\ q | " + " | ".join(f"q = {q}" for q in QS) + " |")
        print("| --- | " + " | ".join("---:" for _ in QS) + " |")
        for n in NS:
            cells = [fmt(grid[(variant, n, q)]) for q in QS]
            print(f"| n = {n} | " + " | ".join(cells) + " |")
        print()


def fmt(x, digits=1):
    if x is None:
        return "–"
    if x >= 1000:
        return f"{x:,.0f}"
    return f"{x:.{digits}f}"


def verdict(ok):
    return "**met**" if ok else "**missed**"


def main():
    root = criterion_dir()
    grid = load_grid(root, load)

    print("### Gradient grid: median ns per state\n")
    print_grid(grid, lambda variant, title: f"**{variant}**: {title}")

    def g(variant, n, q):
        return grid.get((variant, n, q))

    print("### Ratios per (n, q)\n")
    print(
        "| n | q | generated / sin_cos | batch / sin_cos | generated / batch "
        "| generated / value_only | kernel / kernel_value "
        "| num_dual / generated | central_diff / generated |"
    )
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for n in NS:
        for q in QS:
            gen = g("generated", n, q)
            vals = [
                (gen, g("sin_cos", n, q)),
                (g("batch", n, q), g("sin_cos", n, q)),
                (gen, g("batch", n, q)),
                (gen, g("value_only", n, q)),
                (g("kernel", n, q), g("kernel_value", n, q)),
                (g("num_dual", n, q), gen),
                (g("central_diff", n, q), gen),
            ]
            cells = [fmt(a / b, 2) if a and b else "–" for a, b in vals]
            print(f"| {n} | {q} | " + " | ".join(cells) + " |")
    print()

    best = load_grid(root, load_best)
    targets(grid, "medians")
    targets(best, "fastest samples")
    print("### Gradient grid: fastest sample, ns per state\n")
    print_grid(best, lambda variant, title: f"**{variant}** (fastest sample)")
    controller_and_simulation(root)


def targets(grid, label):
    def g(variant, n, q):
        return grid.get((variant, n, q))

    print(f"### Targets (from the {label})\n")
    print("| target | measured | verdict |")
    print("| --- | --- | --- |")
    rows = []
    gen31, sc31 = g("generated", 3, 1), g("sin_cos", 3, 1)
    gen164, sc164 = g("generated", 16, 4), g("sin_cos", 16, 4)
    gen11 = g("generated", 1, 1)
    if gen31 and sc31:
        r = gen31 / sc31
        rows.append(("value+gradient (n=3, q=1) ≤ 2.5× sin_cos", f"{gen31:.1f} / {sc31:.1f} ns = {r:.2f}×", r <= 2.5))
    if gen164 and sc164:
        r = gen164 / sc164
        rows.append(("value+gradient (n=16, q=4) ≤ 6× sin_cos", f"{gen164:.1f} / {sc164:.1f} ns = {r:.2f}×", r <= 6))
    for (n, q, limit) in [(3, 1, 2.5), (16, 4, 6)]:
        bat, sc = g("batch", n, q), g("sin_cos", n, q)
        if bat and sc:
            r = bat / sc
            rows.append((f"batched value+gradient (n={n}, q={q}) ≤ {limit}× sin_cos", f"{bat:.1f} / {sc:.1f} ns = {r:.2f}×", r <= limit))
    ratios = [
        (g("generated", n, q) / g("value_only", n, q), n, q)
        for n in NS
        for q in QS
        if g("generated", n, q) and g("value_only", n, q)
    ]
    if ratios:
        worst = max(ratios)
        rows.append(
            (
                "generated value+gradient ≤ 1.3× generated value-only (every n, q)",
                f"worst {worst[0]:.2f}× at n={worst[1]}, q={worst[2]}; "
                f"{sum(r <= 1.3 for r, _, _ in ratios)}/{len(ratios)} configs ≤ 1.3×",
                worst[0] <= 1.3,
            )
        )
    for base, factor, what in [("num_dual", 10, "num-dual"), ("central_diff", 20, "central differences")]:
        sp = [
            (g(base, n, q) / g("generated", n, q), n, q)
            for n in NS
            for q in QS
            if g(base, n, q) and g("generated", n, q)
        ]
        if sp:
            least = min(sp)
            rows.append(
                (
                    f"≥ {factor}× faster than {what} (every n, q)",
                    f"least {least[0]:.1f}× at n={least[1]}, q={least[2]}; "
                    f"{sum(s >= factor for s, _, _ in sp)}/{len(sp)} configs ≥ {factor}×",
                    least[0] >= factor,
                )
            )
    if gen164 and gen11:
        r = gen164 / gen11
        rows.append(("cost(n=16, q=4) / cost(n=1, q=1) ≤ 3", f"{gen164:.1f} / {gen11:.1f} ns = {r:.2f}×", r <= 3))
    for name, measured, ok in rows:
        print(f"| {name} | {measured} | {verdict(ok)} |")
    print()

    # Linearity in n + q: least-squares fit of the generated cost on n and q.
    print(f"Fits on the {label}:\n")
    pts = [(n, q, g("generated", n, q)) for n in NS for q in QS if g("generated", n, q)]
    if len(pts) >= 3:
        fit(pts, "generated")
        kpts = [(n, q, g("kernel", n, q)) for n in NS for q in QS if g("kernel", n, q)]
        fit(kpts, "kernel")


def controller_and_simulation(root):
    # The controller and simulate benches (per call / per run); a group's folder is looked up as
    # `controller_paper-rp3` first, then as `controller/paper-rp3`.
    benches = [
        (["controller/paper-rp3", "controller/paper-rp4"], ["fixed", "dyn"], 1.0, "ns per call"),
        (["simulate/paper-rp3", "simulate/paper-rp4"], ["adaptive", "rk4_h0.5"], 1e6, "ms per run"),
    ]
    extra = []
    for groups, functions, scale, unit in benches:
        for group in groups:
            for fn in functions:
                v = load(root / group.replace("/", "_") / fn)
                if v is None:
                    v = load(root / group / fn)
                extra.append((f"{group}/{fn}", None if v is None else v / scale, unit))
    if any(v is not None for _, v, _ in extra):
        print("### Controller and simulation\n")
        print("| bench | median | unit |")
        print("| --- | ---: | --- |")
        for name, v, unit in extra:
            print(f"| {name} | {fmt(v, 2)} | {unit} |")
        print()


def fit(pts, name):
    """cost ≈ c0 + cn·n + cq·q, with the residuals and a quadratic-term check."""
    import itertools

    def lstsq(rows, ys):
        # Normal equations, solved by Gaussian elimination (no numpy needed).
        k = len(rows[0])
        a = [[sum(r[i] * r[j] for r in rows) for j in range(k)] for i in range(k)]
        b = [sum(r[i] * y for r, y in zip(rows, ys)) for i in range(k)]
        for i in range(k):
            p = max(range(i, k), key=lambda j: abs(a[j][i]))
            a[i], a[p], b[i], b[p] = a[p], a[i], b[p], b[i]
            for j in range(i + 1, k):
                f = a[j][i] / a[i][i]
                for m in range(i, k):
                    a[j][m] -= f * a[i][m]
                b[j] -= f * b[i]
        x = [0.0] * k
        for i in reversed(range(k)):
            x[i] = (b[i] - sum(a[i][m] * x[m] for m in range(i + 1, k))) / a[i][i]
        return x

    ys = [c for _, _, c in pts]
    lin = lstsq([(1.0, n, q) for n, q, _ in pts], ys)
    quad = lstsq([(1.0, n, q, n * n, n * q) for n, q, _ in pts], ys)
    res = [y - (lin[0] + lin[1] * n + lin[2] * q) for (n, q, _), y in zip(pts, ys)]
    rms = (sum(r * r for r in res) / len(res)) ** 0.5
    mean = sum(ys) / len(ys)
    print(
        f"Linear fit of `{name}` (ns): cost ≈ {lin[0]:.2f} + {lin[1]:.2f}·n + {lin[2]:.2f}·q, "
        f"rms residual {rms:.2f} ns ({100 * rms / mean:.1f}% of the mean); "
        f"with quadratic terms the n² coefficient is {quad[3]:.3f} ns and n·q {quad[4]:.3f} ns.\n"
    )
    del itertools


if __name__ == "__main__":
    main()
