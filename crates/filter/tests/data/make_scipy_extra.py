"""Generate tests/data/scipy_extra.json: scipy.signal.butter + filtfilt for orders 1-8,
including low cutoffs where the (b, a) form is poorly conditioned.

    pip install numpy scipy
    python3 crates/filter/tests/data/make_scipy_extra.py

For high orders at low cutoffs SciPy's own filtfilt(b, a) loses accuracy, so those reference
outputs are computed with sosfiltfilt (padlen set to filtfilt's default) and flagged with
"output_from": "sosfiltfilt". The b, a are always scipy.signal.butter(..., output="ba").
"""
import json
import os

import numpy as np
import scipy
from scipy import signal

rng = np.random.default_rng(20240611)
cases = []
specs = [
    # order, cutoff, rate, padtype, n
    (1, 6.0, 100.0, "odd", 120),
    (3, 8.0, 120.0, "odd", 150),
    (5, 12.0, 250.0, "even", 250),
    (7, 20.0, 200.0, "constant", 300),
    (8, 6.0, 100.0, "odd", 300),
    (8, 1.0, 1000.0, "odd", 3000),
    (3, 40.0, 100.0, None, 100),
    (2, 0.5, 500.0, "odd", 2000),
    (4, 3.0, 60.0, "even", 200),
    (6, 2.0, 500.0, "odd", 1500),
]
for order, fc, fs, pt, n in specs:
    t = np.arange(n) / fs
    x = (np.sin(2 * np.pi * 1.3 * t) + 0.4 * np.cos(2 * np.pi * 4.1 * t + 0.5)
         + 0.1 * rng.standard_normal(n) + 2.0)
    b, a = signal.butter(order, fc, fs=fs)
    padlen = 3 * max(len(a), len(b))
    low = fc / fs < 0.01 and order >= 6
    if low:
        sos = signal.butter(order, fc, fs=fs, output="sos")
        y = signal.sosfiltfilt(sos, x, padtype=pt, padlen=padlen)
        src = "sosfiltfilt"
    else:
        y = signal.filtfilt(b, a, x, padtype=pt, padlen=padlen if pt else None)
        src = "filtfilt"
    cases.append({
        "name": f"order{order}_{fc:g}hz_{fs:g}hz_{pt}",
        "order": order, "cutoff_hz": fc, "rate_hz": fs, "padtype": pt,
        "padlen": padlen, "b": b.tolist(), "a": a.tolist(),
        "input": x.tolist(), "output": y.tolist(), "output_from": src,
    })
out = {
    "generator": "scipy.signal.butter + scipy.signal.filtfilt (sosfiltfilt where flagged)",
    "scipy_version": scipy.__version__, "numpy_version": np.__version__, "cases": cases,
}
path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "scipy_extra.json")
with open(path, "w") as f:
    json.dump(out, f, indent=0)
print("wrote", path)
