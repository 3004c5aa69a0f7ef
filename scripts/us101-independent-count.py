#!/usr/bin/env python3
"""Independent recount of the lane changes and windows of an NGSIM file (DESIGN 2.2-2.3).

Shares no code with spikelane: plain Python, no packages. It is the oracle for the figures that
datasets/tests/ngsim.rs expects on the real US-101 sample, written from the specification:

- lanes: peaks of the Local_X histogram (0.5 ft bins, Gaussian smoothing sigma 1 ft, peaks at
  least 6 ft apart and 10 % of the highest, parabola refinement); edges midway between centres,
  half a spacing beyond the outer ones; a row outside every lane splits the trajectory;
- a trajectory is a contiguous run of frames of one Vehicle_ID;
- lateral speed: least-squares slope of the last 7 positions (0.6 s at 10 Hz), fewer at the start;
- a lane change: a run of at least 10 frames (1 s) in a lane other than the one held before;
  t_c its first frame; t_s walking back while the speed towards the new lane exceeds 0.2 m/s,
  at most 50 frames (5 s);
- windows: 12 steps of 0.1 s ending at every frame from the 13th frame of a trajectory (both
  differentiators full) + 11; left/right if the end lies in [t_s - 30, t_c) frames (H = 3 s),
  keep if no lane crossing lies within 60 frames (6 s) of the window, else dropped.

Usage: scripts/us101-independent-count.py FILE [infer | c1,c2,...]   (lane centres in feet)
On ../shared/data/ngsim-us101/us101-0750.csv it prints 212 lane changes (140 left, 72 right) and
83200 windows (74877 keep, 5595 left, 2728 right).
"""
import csv, math, sys
from collections import defaultdict
FT = 0.3048
path = sys.argv[1]
mode = sys.argv[2] if len(sys.argv) > 2 else "infer"
rows = []
with open(path, newline='') as f:
    r = csv.DictReader(f)
    for d in r:
        rows.append((int(d['Vehicle_ID']), int(d['Frame_ID']), float(d['Local_X'])))
print("rows", len(rows))
# Lane centres
if mode == "infer":
    bin_ = 0.5
    counts = defaultdict(int)
    for _, _, x in rows:
        counts[math.floor(x / bin_)] += 1
    lo, hi = min(counts), max(counts)
    h = [counts.get(b, 0) for b in range(lo, hi + 1)]
    sig = 1.0 / bin_
    reach = math.ceil(3 * sig)
    ker = [math.exp(-0.5 * (k / sig) ** 2) for k in range(-reach, reach + 1)]
    n = len(h)
    sm = [sum(ker[k + reach] * h[i + k] for k in range(-reach, reach + 1) if 0 <= i + k < n) for i in range(n)]
    top = max(sm)
    cand = [i for i in range(n) if (i == 0 or sm[i] > sm[i-1]) and (i == n-1 or sm[i] >= sm[i+1]) and sm[i] >= 0.1 * top]
    cand.sort(key=lambda i: -sm[i])
    kept = []
    for i in cand:
        if all(abs(i - j) * bin_ >= 6.0 for j in kept):
            kept.append(i)
    cents = []
    for i in sorted(kept):
        off = 0.0
        if 0 < i < n - 1:
            a, b, c = sm[i-1], sm[i], sm[i+1]
            den = a - 2*b + c
            if den != 0: off = 0.5 * (a - c) / den
        cents.append((lo + i + 0.5 + off) * bin_)
else:
    cents = [float(v) for v in mode.split(",")]
print("centres ft", [round(c, 2) for c in cents])
cents.sort()
# Lane edges in Local_X (ft): lane i spans [lo_i, hi_i)
edges = []
for i, c in enumerate(cents):
    lo_e = c - 0.5 * (cents[1] - cents[0]) if i == 0 else 0.5 * (cents[i-1] + c)
    hi_e = c + 0.5 * (cents[-1] - cents[-2]) if i == len(cents) - 1 else 0.5 * (c + cents[i+1])
    edges.append((lo_e, hi_e))
def lane_of(x):
    for i, (a, b) in enumerate(edges):
        if a < x <= b:   # lat = -x in [right, left): -b <= -x < -a  <=>  a < x <= b
            return i
    return None
# Trajectories: contiguous frames of one id, split at off-lane rows
trajs = []
cur = None
for vid, fr, x in rows:
    ln = lane_of(x)
    if ln is None:
        cur = None
        continue
    if cur is not None and cur['id'] == vid and fr == cur['f'][-1] + 1:
        cur['f'].append(fr); cur['x'].append(x); cur['l'].append(ln)
    else:
        cur = {'id': vid, 'f': [fr], 'x': [x], 'l': [ln]}
        trajs.append(cur)
print("trajectories", len(trajs))
W = 7
def slope(vals, dt=0.1):
    out = []
    for k in range(len(vals)):
        s = vals[max(0, k - W + 1): k + 1]
        m = len(s)
        if m < 2: out.append(0.0); continue
        mid = (m - 1) / 2
        den = sum((i - mid) ** 2 for i in range(m)) * dt
        out.append(sum((i - mid) * v for i, v in enumerate(s)) / den)
    return out
nl = nr = 0
wk = wl = wr = 0
for t in trajs:
    f, l = t['f'], t['l']
    lat = [-x * FT for x in t['x']]
    vy = slope(lat)
    # changes
    changes = []
    crossings = [f[i] for i in range(1, len(f)) if l[i] != l[i-1]]
    stable = l[0]
    i = 0
    runs = []
    while i < len(f):
        j = i
        while j < len(f) and l[j] == l[i]: j += 1
        runs.append((i, j)); i = j
    for (a, b) in runs:
        if a > 0 and l[a] != stable and b - a >= 10:
            d = 'L' if l[a] < stable else 'R'
            tow = 1.0 if d == 'L' else -1.0
            earliest = max(0, a - 50)
            s = a
            while s > earliest and tow * vy[s-1] > 0.2: s -= 1
            changes.append((d, f[s], f[a]))
            stable = l[a]
    for d, _, _ in changes:
        if d == 'L': nl += 1
        else: nr += 1
    # windows: warm from index 2W-2 (13th sample)
    if len(f) < 2 * W - 1: continue
    warm_frame = f[2 * W - 2]
    for k in range(warm_frame + 11, f[-1] + 1):
        p0, pe = k - 11, k
        cand = [c for c in changes if pe >= c[1] - 30 and pe < c[2]]
        if cand:
            c = min(cand, key=lambda c: c[2])
            if c[0] == 'L': wl += 1
            else: wr += 1
            continue
        if all(x < p0 - 60 or x > pe + 60 for x in crossings):
            wk += 1
print("lane changes", nl + nr, "left", nl, "right", nr)
print("windows", wk + wl + wr, "keep", wk, "left", wl, "right", wr)
