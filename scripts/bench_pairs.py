"""Summarises scripts/bench_pairs.sh's runs: per benchmark the medians of A and B, the median of
the paired ratios B / A and the 95 % t interval of the mean log ratio, as a Markdown table.
    python3 scripts/bench_pairs.py <runs file>   (lines: side pair benchmark milliseconds)"""
import collections
import math
import statistics
import sys

# Student's t, 0.975 quantile, by degrees of freedom.
T975 = {1: 12.71, 2: 4.30, 3: 3.18, 4: 2.78, 5: 2.57, 6: 2.45, 7: 2.36, 8: 2.31, 9: 2.26,
        10: 2.23, 11: 2.20, 12: 2.18, 13: 2.16, 14: 2.14, 15: 2.13}

runs = collections.defaultdict(lambda: {"A": {}, "B": {}})
order = []
with open(sys.argv[1]) as f:
    for line in f:
        side, pair, name, ms = line.split()
        runs[name][side][int(pair)] = float(ms)
        if name not in order:
            order.append(name)
print("| benchmark | A median (ms) | B median (ms) | B / A, median of pairs | 95 % interval |")
print("|---|---:|---:|---:|---|")
for name in order:
    a, b = runs[name]["A"], runs[name]["B"]
    pairs = sorted(set(a) & set(b))
    if len(pairs) < 2:
        continue
    logs = [math.log(b[p] / a[p]) for p in pairs]
    half = T975.get(len(logs) - 1, 1.96) * statistics.stdev(logs) / math.sqrt(len(logs))
    mean = statistics.mean(logs)
    print(f"| `{name}` | {statistics.median(a.values()):.2f} | {statistics.median(b.values()):.2f}"
          f" | {statistics.median([b[p] / a[p] for p in pairs]):.3f}"
          f" | {math.exp(mean - half):.3f} – {math.exp(mean + half):.3f} (n={len(logs)}) |")
