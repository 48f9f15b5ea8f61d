"""SciPy filtfilt on the same data as benches/benches/filter.rs.

48 channels x 100,000 samples, butter(4, 6, fs=100), filtfilt(b, a, x, axis=-1) with SciPy's
defaults (padtype="odd", padlen=15). Prints the best and median wall time of 20 runs and the
throughput in samples per second (all channels), plus sosfiltfilt for reference.

    pip install numpy scipy
    python3 benches/scripts/filtfilt_scipy.py
"""
import statistics
import time

import numpy as np
import scipy
from scipy import signal

CHANNELS, SAMPLES, RATE = 48, 100_000, 100.0


def data():
    t = np.arange(SAMPLES) / RATE
    c = np.arange(CHANNELS)[:, None]
    two_pi = 2 * np.pi
    return (np.sin(two_pi * (0.5 + 0.1 * c) * t)
            + 0.05 * np.sin(two_pi * 37.0 * t + c) + 0.01 * c)


def timeit(fn, runs=20):
    fn()  # warm-up
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times)


def main():
    x = data()
    b, a = signal.butter(4, 6.0, fs=RATE)
    sos = signal.butter(4, 6.0, fs=RATE, output="sos")
    n = CHANNELS * SAMPLES
    print(f"numpy {np.__version__}, scipy {scipy.__version__}")
    for name, fn in [
        ("filtfilt(b, a, x)", lambda: signal.filtfilt(b, a, x, axis=-1)),
        ("sosfiltfilt(sos, x, padlen=15)",
         lambda: signal.sosfiltfilt(sos, x, axis=-1, padlen=15)),
    ]:
        best, med = timeit(fn)
        print(f"{name:34s} best {best * 1e3:8.2f} ms  median {med * 1e3:8.2f} ms  "
              f"{n / med / 1e6:8.1f} Msamples/s (median)")


if __name__ == "__main__":
    main()
