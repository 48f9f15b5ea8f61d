"""Generate tests/data/savgol_scipy.json: scipy.signal.savgol_filter derivatives (mode="interp").

    python3 crates/filter/tests/data/make_savgol_scipy.py
"""
import json
import os

import numpy as np
import scipy
from scipy import signal

rng = np.random.default_rng(7)
cases = []
for window, polyorder, deriv, n, dt in [(7, 2, 1, 60, 0.01), (11, 4, 1, 80, 0.005),
                                         (9, 3, 2, 50, 0.02), (15, 5, 2, 120, 0.004)]:
    t = np.arange(n) * dt
    x = np.sin(2 * np.pi * 1.7 * t + 0.4) + 0.05 * rng.standard_normal(n)
    y = signal.savgol_filter(x, window, polyorder, deriv=deriv, delta=dt, mode="interp")
    cases.append({"window": window, "polyorder": polyorder, "deriv": deriv, "dt": dt,
                  "input": x.tolist(), "output": y.tolist()})
path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "savgol_scipy.json")
with open(path, "w") as f:
    json.dump({"generator": "scipy.signal.savgol_filter(mode='interp')",
               "scipy_version": scipy.__version__, "cases": cases}, f, indent=0)
print("wrote", path)
