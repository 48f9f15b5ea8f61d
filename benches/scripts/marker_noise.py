#!/usr/bin/env python3
"""Noise on a TRC's markers (docs/ACCURACY.md, "Correlated marker noise at high rates"):
Gaussian, of standard deviation SIGMA_MM per coordinate, white (TAU_S = 0) or AR(1) with the
correlation time TAU_S (x_k = phi x_(k-1) + w_k, phi = exp(-dt / TAU_S), the same marginal
standard deviation), seeded.

    python3 marker_noise.py IN.trc OUT.trc SIGMA_MM TAU_S SEED
"""
import sys, numpy as np
src, dst, sigma_mm, tau_s, seed = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4]), int(sys.argv[5])
lines = open(src).read().split('\n')
# header: first 5 lines (+ possibly a blank line)
hdr = []
i = 0
while i < len(lines):
    hdr.append(lines[i]); i += 1
    if len(hdr) >= 5 and (i >= len(lines) or lines[i].strip() == '' or lines[i][0].isdigit()):
        break
while i < len(lines) and lines[i].strip() == '':
    hdr.append(lines[i]); i += 1
rows = [l for l in lines[i:] if l.strip()]
data = np.array([[float(x) if x else np.nan for x in r.split('\t')] for r in rows])
rate = float(hdr[2].split('\t')[0])
dt = 1.0 / rate
rng = np.random.default_rng(seed)
xyz = data[:, 2:]
n, c = xyz.shape
if tau_s <= 0:
    e = rng.standard_normal((n, c)) * sigma_mm
else:
    phi = np.exp(-dt / tau_s)
    w = rng.standard_normal((n, c)) * sigma_mm * np.sqrt(1 - phi * phi)
    e = np.empty((n, c)); e[0] = rng.standard_normal(c) * sigma_mm
    for k in range(1, n):
        e[k] = phi * e[k - 1] + w[k]
units = hdr[2].split('\t')[4]
scale = 1.0 if units == 'mm' else 0.001
data[:, 2:] = xyz + e * scale
with open(dst, 'w') as f:
    f.write('\n'.join(hdr) + '\n')
    for r in data:
        f.write('%d\t%.6f' % (int(r[0]), r[1]) + ''.join('\t%.6f' % v for v in r[2:]) + '\n')
