#!/usr/bin/python3
"""The performance tables (Markdown) of README.md and docs/performance.md from one `quatvk bench` JSON.

    /usr/bin/python3 scripts/perf_table.py bench.json [--n N] [--summary] > perf.md

--summary prints only the first part (the run's header line and the throughput table): the
README's table. Without it the small-call, host-share, crossover and fixed-cost tables follow
(docs/performance.md).

Per operation, at the largest n measured (or --n N where measured): throughput of the GPU
(device time, the call, end to end) against the CPU reference and the fastest one-thread
baseline, with the baseline/GPU ratio paired per pass; then the small-call costs (n = 1, 64,
1024, 16384) and the fixed costs. Every figure comes from the one file: nothing is typed in.
"""
import argparse
import json
import sys


HBM_TBPS = 3.35  # H100 SXM5 HBM3, NVIDIA's data sheet
PCIE_GBPS = 64.0  # PCIe 5.0 x16, one direction, before protocol overhead


def mps(items_per_s):
    return "–" if items_per_s is None else f"{items_per_s / 1e6:.3g} M/s"


def ms(v):
    if v is None:
        return "–"
    return f"{v * 1e3:.3g} µs" if v < 1 else f"{v:.3g} ms"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("json")
    ap.add_argument("--n", type=int, help="the size to tabulate (default: the largest measured per op)")
    ap.add_argument("--summary", action="store_true", help="only the header line and the throughput table (README.md)")
    a = ap.parse_args()
    with open(a.json) as f:
        d = json.load(f)
    h, res = d["header"], d["results"]
    ratios = {(r["op"], r["n"], r["baseline"]): r for r in d.get("paired_ratios", [])}
    ops = h.get("ops") or list(d.get("bytes_per_item", {}).keys())
    rec = {}
    for r in res:
        rec[(r["op"], r["n"], r["backend"])] = r

    out = []
    out.append(f"Measured with `quatvk bench{' --quick' if h.get('quick') else ''}` on {h['device']} ({h['device_type']}, "
               f"{h['driver']}); CPU {h['cpu_model']}, {h['threads']} threads; memcpy {h['memcpy_gb_per_s']:.3g} GB/s"
               + (f", device copy kernel {h['device_copy_gb_per_s']:.3g} GB/s" if h.get("device_copy_gb_per_s") else "")
               + f"; {h['date']}, commit `{h['git_commit'][:12]}`"
               + (f", version {h['version']}" if h.get("version") else "")
               + (" — validation layer ON, not representative" if h.get("validation") else "") + ".")
    out.append("")
    out.append("| operation | n | GPU (device time) | GPU call | GPU end to end | CPU reference | best 1-thread baseline | baseline / GPU end to end (paired) |")
    out.append("|---|---:|---:|---:|---:|---:|---:|---:|")
    for op in ops:
        sizes = sorted({r["n"] for r in res if r["op"] == op and r["backend"] == "gpu" and r["n"] is not None})
        if not sizes:
            continue
        n = a.n if a.n in sizes else sizes[-1]
        g = rec.get((op, n, "gpu"))
        c = rec.get((op, n, "cpu_ref"))
        others = [rec[k] for k in rec if k[0] == op and k[1] == n and k[2] not in ("gpu", "cpu_ref")]
        best = max(others, key=lambda r: r["items_per_s"] or 0) if others else c
        e2e = n / (g["e2e_ms"] / 1e3) if g and g["e2e_ms"] else None
        wall = n / (g["wall_ms"] / 1e3) if g and g["wall_ms"] else None
        dev = n / (g["device_ms"] / 1e3) if g and g["device_ms"] else None
        pr = ratios.get((op, n, best["backend"])) if best else None
        ratio = pr.get("baseline_over_gpu_e2e") if pr else None
        out.append(f"| {op} | {n:,} | {mps(dev)} | {mps(wall)} | {mps(e2e)} | {mps(c['items_per_s'] if c else None)} | "
                   f"{mps(best['items_per_s']) + ' (' + best['backend'] + ')' if best else '–'} | "
                   f"{'–' if ratio is None else f'{ratio:.2f}×'} |")
    if a.summary:
        print("\n".join(out))
        return
    out.append("")
    small = [n for n in (1, 64, 1024, 16384) if any(r["n"] == n and r["backend"] == "gpu" and r["op"] in ops for r in res)]
    if small:
        out.append("Per-call time (wall) of small calls, GPU / CPU reference:")
        out.append("")
        out.append("| operation | " + " | ".join(f"n = {n:,}" for n in small) + " |")
        out.append("|---|" + "---:|" * len(small))
        for op in ops:
            cells = []
            for n in small:
                g, c = rec.get((op, n, "gpu")), rec.get((op, n, "cpu_ref"))
                cells.append(f"{ms(g['wall_ms']) if g else '–'} / {ms(c['wall_ms']) if c else '–'}")
            if any(c != "– / –" for c in cells):
                out.append(f"| {op} | " + " | ".join(cells) + " |")
        out.append("")
    # The host's share of each GPU call at the two largest sizes measured for the op: on a real GPU
    # the device part shrinks 10-100x and the host part stays (older JSON files have no host_ms).
    if any("host_ms" in r for r in res):
        out.append("The host's share of the GPU call (host = wall − device), at the two largest sizes of each operation:")
        out.append("")
        out.append("| operation | n | device ms | wall ms | host share | n | device ms | wall ms | host share |")
        out.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
        for op in ops:
            sizes = sorted({r["n"] for r in res if r["op"] == op and r["backend"] == "gpu" and r["n"]})[-2:]
            cells = []
            for n in sizes:
                g = rec.get((op, n, "gpu"))
                if g and g.get("host_ms") is not None and g["wall_ms"]:
                    cells.append(f"{n:,} | {g['device_ms']:.3g} | {g['wall_ms']:.3g} | "
                                 f"{100 * g['host_ms'] / g['wall_ms']:.0f} %")
            if cells:
                out.append(f"| {op} | " + " | ".join(cells) + " |")
        out.append("")
    # A model of the same calls on a real GPU (until one is measured): the host part measured here
    # stays, the device part becomes the bytes moved at an H100's HBM bandwidth, and the bytes cross
    # PCIe unless they already live on the device. The largest of the three names the bottleneck.
    bpi = d.get("bytes_per_item", {})
    if any("host_ms" in r for r in res) and bpi:
        out.append(f"A model of a real GPU (H100 SXM: HBM {HBM_TBPS} TB/s, PCIe 5 x16 {PCIE_GBPS} GB/s), at the largest "
                   "size of each operation: the host part measured here, the device part predicted from the bytes "
                   "moved (bytes_per_item of this run):")
        out.append("")
        out.append("| operation | n | bytes/item | host ns/item (measured) | HBM ns/item (model) | PCIe ns/item (model) "
                   "| bottleneck |")
        out.append("|---|---:|---:|---:|---:|---:|---|")
        for op in ops:
            sizes = sorted({r["n"] for r in res if r["op"] == op and r["backend"] == "gpu" and r["n"]})
            g = rec.get((op, sizes[-1], "gpu")) if sizes else None
            if not g or g.get("host_ms") is None or op not in bpi:
                continue
            n, b = sizes[-1], bpi[op]
            host = max(g["host_ms"], 0.0) * 1e6 / n
            hbm = b / (HBM_TBPS * 1e3)
            pcie = b / PCIE_GBPS
            name = max((host, "host"), (hbm, "HBM"), (pcie, "PCIe"))[1]
            out.append(f"| {op} | {n:,} | {b:.0f} | {host:.3g} | {hbm:.3g} | {pcie:.3g} | {name} |")
        out.append("")
    cross = d.get("crossover_vs_cpu_ref", {})
    if cross:
        out.append("GPU end to end faster than the CPU reference from n = (measured sizes; – = not at the largest size): "
                   + ", ".join(f"{op} {'–' if v is None else f'{v:,}'}" for op, v in cross.items()) + ".")
        out.append("")
    fixed = [r for r in res if r["op"] not in ops]
    if fixed:
        out.append("| fixed cost | n | wall | device |")
        out.append("|---|---:|---:|---:|")
        for r in fixed:
            nstr = "" if r["n"] is None else f"{r['n']:,}"
            name = r["op"] if r["backend"] == "gpu" else f"{r['op']} ({r['backend']})"
            out.append(f"| {name} | {nstr} | {ms(r['wall_ms'])} | {ms(r['device_ms'])} |")
    print("\n".join(out))


if __name__ == "__main__":
    sys.exit(main())
